"""AdaFold's learned model: the forward model f_θ and the adaptation module g_ψ (SPEC §4).

- :class:`ForwardModel` (f_θ): PointNet++ segmentation branch. Per point it sees the position
  relative to the gripper and the absolute position; per sample (shared by all points) the
  gripper, the action and the latent z. SA (ratio 0.5, r 0.025 m), SA (0.25, r 0.05 m), global
  SA, FP with k = 1 / 3 / 3, a head to 3, residual output: ``p_next = p + v * head(...)``.
- :class:`AdaptationModule` (g_ψ): the classification branch (SA, SA, global SA) on each of the
  last K + 1 frames (the current frame's action zeroed), a tanh RNN over the frames, then an
  MLP to z.
- :class:`AdaFoldModel`: both, with :meth:`AdaFoldModel.encode`, :meth:`AdaFoldModel.step`,
  :meth:`AdaFoldModel.unroll` (M autoregressive steps) and :meth:`AdaFoldModel.predict_candidates`
  (all N candidates of a plan, one batch per horizon step, farthest-point indices computed once).

Sizes (:data:`SIZES`): ``paper`` has the reference code's widths (SA 64-64-128 / 128-128-256 /
256-512-1024, FP 256-256 / 256-128 / 128-128-128, head 128-128-3, 64 neighbours, RNN 256, z 32);
``small`` a quarter of the widths and 8 neighbours, sized for planning on a CPU.

Checkpoints are a safetensors file of the weights and a JSON file of the config (and the
training record); loading never unpickles.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import torch
from torch import Tensor, nn

from halffold.learn.reader import ClothReader
from halffold.nn.checkpoint import CheckpointError, load_weights, read_record, save_weights, write_record
from halffold.nn.pointnet import (
    FeaturePropagation,
    GlobalAbstraction,
    SetAbstraction,
    ball_query,
    farthest_point_sample,
    gather,
    knn,
    mlp,
)

__all__ = ["SIZES", "model_config", "ForwardModel", "AdaptationModule", "AdaFoldModel", "save", "load"]

_PAPER: dict[str, Any] = {
    "sa1": [64, 64, 128],
    "sa2": [128, 128, 256],
    "global": [256, 512, 1024],
    "fp3": [256, 256],
    "fp2": [256, 128],
    "fp1": [128, 128, 128],
    "head": [128, 128],
    "k": 64,
    "rnn": 256,
    "z_mlp": 128,
}
_SMALL: dict[str, Any] = {
    "sa1": [16, 16, 32],
    "sa2": [32, 32, 64],
    "global": [64, 128, 256],
    "fp3": [64, 64],
    "fp2": [64, 32],
    "fp1": [32, 32, 32],
    "head": [32, 32],
    "k": 8,
    "rnn": 64,
    "z_mlp": 64,
}
#: The model sizes.
SIZES: dict[str, dict[str, Any]] = {"paper": _PAPER, "small": _SMALL}

_COMMON: dict[str, Any] = {
    "ratios": [0.5, 0.25],
    "radii": [0.025, 0.05],
    "fp_k": [1, 3, 3],
    "z_dim": 32,
    "history": 3,
    "action_norm": 0.03,
    "labels": True,
    "adaptation": True,
    # Recompute the neighbour graph from the predicted cloud every this many steps of a rollout
    # (0: the observed frame's graph for the whole rollout, as the first shipped models did).
    "graph_refresh": 0,
    # A linear read-out of the cloth from z (trained by `halffold train --cloth-loss` only).
    "cloth_head": False,
    # g_ψ also sees each tracked point's motion since the previous frame (needs the points in the
    # same order in every frame: particles, not camera clouds).
    "z_motion": False,
    # z also holds the cloth read linearly from the episode's first frame (learn/reader.py; particles
    # only). f_θ sees its two numbers after g_ψ's z; without g_ψ (adaptation False) they are all of z.
    "cloth_reader": False,
    # The reader's numbers are multiplied by this before f_θ sees them. Adam moves a weight by
    # about the same amount whatever its input's scale, so a gain of G is a learning rate G times
    # higher on f_θ's cloth inputs alone (a fine-tune from a model that learned without them).
    "cloth_gain": 1.0,
    # The reader's numbers also scale and shift f_θ's per-point features before its head (FiLM):
    # the cloth changes how the cloth moves, a product of cloth and state that a bias reaches
    # only through the layers after it.
    "cloth_film": False,
}


def model_config(size: str = "small", **overrides: Any) -> dict[str, Any]:
    """The full config of a size (``small`` or ``paper``) with ``overrides`` (e.g.
    ``labels=False`` for AdaFold-NL, ``adaptation=False`` for a model without g_ψ)."""
    if size not in SIZES:
        raise ValueError(f"unknown model size {size!r}; expected one of {sorted(SIZES)}")
    cfg = {"size": size, **copy.deepcopy(_COMMON), **copy.deepcopy(SIZES[size])}
    unknown = set(overrides) - set(cfg)
    if unknown:
        raise TypeError(f"unknown model settings: {sorted(unknown)}")
    cfg.update(overrides)
    return cfg


class Graph(NamedTuple):
    """Indices of one cloud's PointNet++ graph (batch B, or 1 shared by a batch)."""

    c1: Tensor  #: farthest points of the first set abstraction (B, M1)
    c2: Tensor  #: farthest points of the second, into the first's (B, M2)
    nb1: Tensor  #: ball of each first-level centre (B, M1, k)
    nb2: Tensor  #: ball of each second-level centre (B, M2, k)
    up2: Tensor  #: nearest second-level centres of each first-level one (B, M1, 3)
    up1: Tensor  #: nearest first-level centres of each point (B, P, 3)

    def expand(self, b: int) -> Graph:
        return Graph(*(t.expand(b, *t.shape[1:]) for t in self))

    def flatten(self) -> Graph:
        """(B, F, ...) fields of F frames per sample as (B * F, ...)."""
        return Graph(*(t.reshape(-1, *t.shape[2:]) for t in self))

    @classmethod
    def from_batch(cls, batch: Mapping[str, Tensor], prefix: str = "") -> Graph | None:
        """The graph a training batch carries (``Windows.precompute_graphs``): fields
        ``prefix + name``, stored narrow, as indices; None when the batch has none."""
        if prefix + "nb1" not in batch:
            return None
        return cls(*(batch[prefix + name].long() for name in cls._fields))


_POS_SCALE = 10.0  # metres -> decimetres: the cloth's coordinates become O(1)
_MOTION_SCALE = 100.0  # metres -> centimetres: a point moves ~1 cm per step


def _centres(sa1: SetAbstraction, sa2: SetAbstraction, pos: Tensor) -> tuple[Tensor, Tensor]:
    c1 = farthest_point_sample(pos, sa1.num_centres(pos.shape[1]))
    c2 = farthest_point_sample(gather(pos, c1), sa2.num_centres(c1.shape[1]))
    return c1, c2


def _zero_linear(n_in: int, n_out: int) -> nn.Linear:
    layer = nn.Linear(n_in, n_out)
    nn.init.zeros_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer


class ForwardModel(nn.Module):
    """f_θ: the cloud after one action (see the module docstring)."""

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        super().__init__()
        self.v = float(cfg["action_norm"])
        # z: g_ψ's, then the cloth reader's two numbers (either may be absent)
        z = int(cfg["z_dim"]) * bool(cfg["adaptation"]) + 2 * bool(cfg.get("cloth_reader"))
        point_in, sample_in = 6, 6 + z  # [p - g, p] per point; [g, a / v, z] per sample
        self.sample_in = sample_in
        k, (r1, r2), (q1, q2) = int(cfg["k"]), cfg["radii"], cfg["ratios"]
        self.sa1 = SetAbstraction(q1, r1, k, point_in, cfg["sa1"])
        self.sample_bias = nn.Linear(sample_in, cfg["sa1"][0])
        self.sa2 = SetAbstraction(q2, r2, k, self.sa1.out_features, cfg["sa2"])
        self.glob = GlobalAbstraction(self.sa2.out_features, cfg["global"])
        k3, k2, k1 = cfg["fp_k"]
        self.fp3 = FeaturePropagation(k3, self.glob.out_features, self.sa2.out_features, cfg["fp3"])
        self.fp2 = FeaturePropagation(k2, self.fp3.out_features, self.sa1.out_features, cfg["fp2"])
        self.fp1 = FeaturePropagation(k1, self.fp2.out_features, point_in + sample_in, cfg["fp1"])
        self.head = nn.Sequential(mlp([self.fp1.out_features, *cfg["head"]]), nn.Linear(cfg["head"][-1], 3))
        #: The cloth's scale and shift of the head's input features (``cloth_film``).
        self.film = _zero_linear(2, 2 * self.fp1.out_features) if cfg.get("cloth_film") else None

    def centres(self, pos: Tensor) -> tuple[Tensor, Tensor]:
        """The farthest-point indices of both set abstractions for ``pos`` (B, P, 3)."""
        return _centres(self.sa1, self.sa2, pos)

    def graph(self, pos: Tensor, centres: tuple[Tensor, Tensor] | None = None) -> Graph:
        """The sampling and neighbourhood indices of ``pos`` (B, P, 3): farthest points of both
        set abstractions (or ``centres``, found earlier), their ball queries and the
        interpolation neighbours. For tracked points they are computed on the observed frame
        and reused by every predicted step."""
        c1, c2 = self.centres(pos) if centres is None else centres
        p1 = gather(pos, c1)
        p2 = gather(p1, c2)
        nb1 = ball_query(pos, p1, self.sa1.radius, self.sa1.k)
        nb2 = ball_query(p1, p2, self.sa2.radius, self.sa2.k)
        up2 = knn(p2, p1, self.fp2.k)[1]
        up1 = knn(p1, pos, self.fp1.k)[1]
        return Graph(c1, c2, nb1, nb2, up2, up1)

    def forward(
        self,
        pos: Tensor,
        gripper: Tensor,
        action: Tensor,
        z: Tensor | None,
        graph: Graph | None = None,
    ) -> Tensor:
        """``pos`` (B, P, 3) m, ``gripper`` (B, 3) m, ``action`` (B, 3) m, ``z`` (B, Z) or None;
        ``graph`` from :meth:`graph` (batch B or 1; computed from ``pos`` when None).
        Returns the next positions (B, P, 3)."""
        if graph is None:
            graph = self.graph(pos)
        s = _POS_SCALE
        point = torch.cat([(pos - gripper.unsqueeze(1)) * s, pos * s], dim=-1)
        parts = [gripper * s, action / self.v]
        if z is not None and self.sample_in > 6:
            parts.append(z)
        sample = torch.cat(parts, dim=-1)
        p1, f1, _ = self.sa1(pos, point, graph.c1, feat_bias=self.sample_bias(sample), neighbours=graph.nb1)
        p2, f2, _ = self.sa2(p1, f1, graph.c2, neighbours=graph.nb2)
        g = self.glob(p2, f2).unsqueeze(1)
        h2 = self.fp3(g, p2[:, :1], f2, p2)
        h1 = self.fp2(h2, p2, f1, p1, graph.up2)
        h0 = self.fp1(h1, p1, point, pos, graph.up1, shared=sample)
        if self.film is not None and z is not None:  # the cloth reader's numbers end z
            scale, shift = self.film(z[:, -2:]).unsqueeze(1).chunk(2, dim=-1)
            h0 = h0 * (1.0 + scale) + shift
        return pos + self.v * self.head(h0)


class AdaptationModule(nn.Module):
    """g_ψ: z from the last K + 1 frames (see the module docstring)."""

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        super().__init__()
        self.v = float(cfg["action_norm"])
        k, (r1, r2), (q1, q2) = int(cfg["k"]), cfg["radii"], cfg["ratios"]
        #: Whether each point's motion since the previous frame is one of its features: a set
        #: abstraction of one frame sees shapes, not how each point moved, and the cloth's
        #: stiffness shows in the motion (bench/cloth_identifiability.py).
        self.motion = bool(cfg.get("z_motion", False))
        self.sa1 = SetAbstraction(q1, r1, k, 9 if self.motion else 6, cfg["sa1"])
        self.sample_bias = nn.Linear(6, cfg["sa1"][0])
        self.sa2 = SetAbstraction(q2, r2, k, self.sa1.out_features, cfg["sa2"])
        self.glob = GlobalAbstraction(self.sa2.out_features, cfg["global"])
        self.rnn = nn.RNN(self.glob.out_features + 6, int(cfg["rnn"]), nonlinearity="tanh", batch_first=True)
        self.out = nn.Sequential(
            mlp([int(cfg["rnn"]), int(cfg["z_mlp"])]), nn.Linear(int(cfg["z_mlp"]), int(cfg["z_dim"]))
        )

    def forward(self, points: Tensor, gripper: Tensor, action: Tensor, graph: Graph | None = None) -> Tensor:
        """``points`` (B, F, P, 3), ``gripper`` (B, F, 3), ``action`` (B, F, 3) (the last
        frame's action zero), optional ``graph`` of each frame (fields (B, F, ...)) -> z (B, Z)."""
        b, f, p, _ = points.shape
        pos = points.reshape(b * f, p, 3)
        g = gripper.reshape(b * f, 3)
        s = _POS_SCALE
        features = [(pos - g.unsqueeze(1)) * s, pos * s]
        if self.motion:  # the first frame (and the padding copies of frame 0) did not move
            moved = points - torch.cat([points[:, :1], points[:, :-1]], dim=1)
            features.append(moved.reshape(b * f, p, 3) * _MOTION_SCALE)
        point = torch.cat(features, dim=-1)
        sample = torch.cat([g * s, action.reshape(b * f, 3) / self.v], dim=-1)
        flat = graph.flatten() if graph is not None else None
        c1, c2, nb1, nb2 = (None,) * 4 if flat is None else (flat.c1, flat.c2, flat.nb1, flat.nb2)
        p1, f1, _ = self.sa1(pos, point, c1, feat_bias=self.sample_bias(sample), neighbours=nb1)
        p2, f2, _ = self.sa2(p1, f1, c2, neighbours=nb2)
        e = self.glob(p2, f2).reshape(b, f, -1)
        h, _ = self.rnn(torch.cat([e, sample.reshape(b, f, 6)], dim=-1))
        return self.out(h[:, -1])


def _widened(layer: nn.Linear, extra: int) -> nn.Linear:
    """``layer`` with ``extra`` more inputs after its own, their weights zero: the same outputs."""
    new = nn.Linear(layer.in_features + extra, layer.out_features, bias=layer.bias is not None)
    new = new.to(layer.weight.device)
    with torch.no_grad():
        new.weight.zero_()
        new.weight[:, : layer.in_features] = layer.weight
        if layer.bias is not None:
            new.bias.copy_(layer.bias)
    return new


class AdaFoldModel(nn.Module):
    """f_θ and g_ψ with the config they were built from (``self.config``)."""

    def __init__(self, cfg: Mapping[str, Any] | None = None, **overrides: Any) -> None:
        super().__init__()
        cfg = dict(cfg) if cfg is not None else model_config(**overrides)
        self.config = cfg
        self.forward_model = ForwardModel(cfg)
        self.adaptation = AdaptationModule(cfg) if cfg["adaptation"] else None
        #: A linear read-out of the cloth from z, trained only by ``halffold train --cloth-loss``
        #: (an objective that needs the cloth in z); the planner never uses it.
        self.cloth_head = nn.Linear(self.z_dim, 2) if cfg.get("cloth_head") and self.adaptation else None
        #: The cloth read from the episode's first frame, joined to z (``cloth_reader``).
        self.reader: ClothReader | None = None
        if cfg.get("cloth_reader"):
            self.reader = ClothReader(int(cfg["num_points"]))

    def add_cloth_reader(self, num_points: int) -> ClothReader:
        """Gives a model built without one (an ``--init`` checkpoint) a cloth reader (unfitted:
        :meth:`ClothReader.fit`), and f_θ two more z inputs with zero weights: the same
        predictions until training moves them; kept in its config."""
        if self.reader is not None:
            return self.reader
        f = self.forward_model
        f.sample_bias = _widened(f.sample_bias, 2)
        first = f.fp1.net[0]
        assert isinstance(first, nn.Linear)
        f.fp1.net[0] = _widened(first, 2)  # the sample's features come last in FP1's input too
        f.sample_in += 2
        device = next(self.parameters()).device
        self.config["cloth_reader"] = True
        self.config["num_points"] = int(num_points)
        self.reader = ClothReader(num_points).to(device)
        return self.reader

    def add_cloth_film(self) -> nn.Linear:
        """Gives f_θ the cloth's scale and shift of its head's features (``cloth_film``), with zero
        weights: the same predictions until training moves them; kept in its config."""
        if self.reader is None:
            raise ValueError("the cloth's FiLM reads the cloth reader's numbers: add the reader first (--cloth-reader)")
        f = self.forward_model
        if f.film is None:
            f.film = _zero_linear(2, 2 * f.fp1.out_features).to(next(self.parameters()).device)
        self.config["cloth_film"] = True
        return f.film

    def set_cloth_gain(self, gain: float) -> None:
        """Sets ``cloth_gain`` with f_θ's weights on the cloth's numbers rescaled by old / new, so
        that every prediction stays as it was: a fine-tune that raises the gain raises the learning
        rate on those weights alone (under Adam a weight moves by about lr per step), not the
        cloth's weight in the predictions."""
        if self.reader is None:
            raise ValueError("cloth_gain scales the cloth reader's numbers: this model has none")
        ratio = float(self.config.get("cloth_gain", 1.0)) / float(gain)
        f = self.forward_model
        first = f.fp1.net[0]
        assert isinstance(first, nn.Linear)
        with torch.no_grad():  # the reader's two numbers are the last inputs of both layers
            f.sample_bias.weight[:, -2:] *= ratio
            first.weight[:, -2:] *= ratio
            if f.film is not None:
                f.film.weight *= ratio
        self.config["cloth_gain"] = float(gain)

    def add_motion(self) -> None:
        """Gives g_ψ of a model built without them (an ``--init`` checkpoint) the points' motion as
        features, with zero weights: the same z until training moves them; kept in its config."""
        if self.adaptation is None:
            raise ValueError("the motion features are g_ψ's: this model has no adaptation module")
        if self.adaptation.motion:
            return
        self.adaptation.sa1.first_feat = _widened(self.adaptation.sa1.first_feat, 3)
        self.adaptation.motion = True
        self.config["z_motion"] = True

    def add_cloth_head(self) -> nn.Linear:
        """Gives a model built without one (e.g. an ``--init`` checkpoint) a fresh cloth head, kept in its config."""
        if self.adaptation is None:
            raise ValueError("a cloth head reads z: this model has no adaptation module")
        if self.cloth_head is None:
            self.config["cloth_head"] = True
            device = next(self.parameters()).device
            self.cloth_head = nn.Linear(self.z_dim, 2).to(device)
        return self.cloth_head

    @property
    def z_dim(self) -> int:
        return int(self.config["z_dim"])

    @property
    def takes_z(self) -> bool:
        """Whether f_θ takes a z: from g_ψ, the cloth reader, or both (:meth:`encode` is None otherwise)."""
        return self.adaptation is not None or self.reader is not None

    def encode(
        self,
        points: Tensor,
        gripper: Tensor,
        action: Tensor,
        graph: Graph | None = None,
        first: tuple[Tensor, Tensor] | None = None,
    ) -> Tensor | None:
        """z (B, Z) from a history (B, K+1, P, 3) (None without adaptation or cloth reader);
        ``graph``: each frame's (fields (B, K+1, ...)), computed when None. With a cloth reader,
        ``first``: the episode's first frame (points (B, P, 3), gripper (B, 3)), whose cloth joins
        z (without g_ψ it is all of z: a z that holds the cloth and nothing of the fold's state)."""
        z = self.adaptation(points, gripper, action, graph) if self.adaptation is not None else None
        if self.reader is None:
            return z
        if first is None:
            raise ValueError("this model reads the cloth from the episode's first frame: pass first=(points, gripper)")
        cloth = self.reader(*first) * float(self.config.get("cloth_gain", 1.0))
        return cloth if z is None else torch.cat([z, cloth], dim=-1)

    @torch.no_grad()
    def frame_graphs(self, points: Tensor, chunk: int = 1024) -> Graph:
        """The graph (:meth:`ForwardModel.graph`) of each of many frames (F, P, 3), in chunks,
        as int16. A training sample's graph is its clean frame's: farthest points and
        neighbours do not change under the augmentation's rotations and translations, and
        its ±5 % scale or noise should not change which points are neighbours (the planner
        builds its graph from the observed cloth too). One ball query per frame instead of
        one per batch."""
        parts = [self.forward_model.graph(points[i : i + chunk]) for i in range(0, points.shape[0], chunk)]
        return Graph(*(torch.cat(field).to(torch.int16) for field in zip(*parts)))

    def step(
        self, pos: Tensor, gripper: Tensor, action: Tensor, z: Tensor | None, graph: Graph | None = None
    ) -> Tensor:
        """One forward step (:meth:`ForwardModel.forward`)."""
        return self.forward_model(pos, gripper, action, z, graph)

    def unroll(
        self,
        pos: Tensor,
        gripper: Tensor,
        action: Tensor,
        z: Tensor | None,
        graph: Graph | None = None,
    ) -> Tensor:
        """M autoregressive steps: ``pos`` (B, P, 3), ``gripper`` (B, M+1, 3) (before each
        action, then after the last), ``action`` (B, M, 3) -> (B, M, P, 3). The graph of the
        first frame (``graph``, or computed from ``pos``) is reused (the points are tracked),
        or recomputed from the prediction every ``graph_refresh`` steps of the config."""
        if graph is None:
            graph = self.forward_model.graph(pos)
        refresh = self.graph_refresh
        out = []
        x = pos
        for m in range(action.shape[1]):
            if refresh and m > 0 and m % refresh == 0:
                graph = self.forward_model.graph(x.detach())
            x = self.step(x, gripper[:, m], action[:, m], z, graph)
            out.append(x)
        return torch.stack(out, dim=1)

    @property
    def graph_refresh(self) -> int:
        return int(self.config.get("graph_refresh", 0))

    def forward(
        self,
        hist_points: Tensor,
        hist_gripper: Tensor,
        hist_action: Tensor,
        pos: Tensor,
        gripper: Tensor,
        action: Tensor,
        hist_graph: Graph | None = None,
        graph: Graph | None = None,
    ) -> Tensor:
        """Training: z from the history, then :meth:`unroll` (optional graphs of the history
        frames and of the current frame)."""
        z = self.encode(hist_points, hist_gripper, hist_action, hist_graph)
        return self.unroll(pos, gripper, action, z, graph)

    def forward_batch(self, batch: Mapping[str, Tensor]) -> Tensor:
        """:meth:`forward` on a batch of ``Windows.sample`` (as tensors), with the graphs it
        carries: the predicted (B, M, P, 3)."""
        return self.forward_batch_z(batch)[0]

    def forward_batch_z(self, batch: Mapping[str, Tensor]) -> tuple[Tensor, Tensor | None]:
        """:meth:`forward_batch` and the z it planned with (None without adaptation)."""
        t = batch
        z = self.encode_batch(t)
        return self.unroll(t["points"], t["gripper"], t["action"], z, Graph.from_batch(t)), z

    def encode_batch(self, batch: Mapping[str, Tensor]) -> Tensor | None:
        """:meth:`encode` on a batch of ``Windows.sample`` (as tensors)."""
        t = batch
        first = (t["first_points"], t["first_gripper"]) if self.reader is not None else None
        return self.encode(t["hist_points"], t["hist_gripper"], t["hist_action"], Graph.from_batch(t, "hist_"), first)

    @torch.no_grad()
    def predict_candidates(
        self,
        pos: Tensor,
        gripper: Tensor,
        actions: Tensor,
        paths: Tensor,
        lengths: Tensor,
        z: Tensor | None,
        forward: Any = None,
    ) -> Tensor:
        """All N candidates of a plan from one observation: ``pos`` (P, 3), ``gripper`` (3,),
        ``actions``/``paths`` (N, L, 3), ``lengths`` (N,), ``z`` (1, Z) or None ->
        (N, L, P, 3). Horizon step l runs one batch of the candidates still moving; padded
        steps repeat the last prediction. The observation's graph is computed once (and every
        ``graph_refresh`` steps from the predictions, per candidate). ``forward``: the forward
        model to call (e.g. ``torch.compile(model.forward_model)``; default: its own)."""
        n, steps = actions.shape[0], actions.shape[1]
        graph = self.forward_model.graph(pos.unsqueeze(0))
        out = pos.new_empty(n, steps, pos.shape[0], 3)
        x = pos.unsqueeze(0).expand(n, -1, -1).contiguous()
        g = gripper.unsqueeze(0).expand(n, -1)
        zz = z.expand(n, -1) if z is not None else None
        refresh, per_candidate = self.graph_refresh, False
        step = forward if forward is not None else self.forward_model
        for k in range(steps):
            active = torch.nonzero(lengths > k).flatten()
            if refresh and k > 0 and k % refresh == 0:
                graph, per_candidate = self.forward_model.graph(x), True  # one graph per candidate
            if active.numel() > 0:
                g_k = Graph(*(t[active] for t in graph)) if per_candidate else graph
                xa = step(x[active], g[active], actions[active, k], zz[active] if zz is not None else None, g_k)
                x = x.clone()
                x[active] = xa
            out[:, k] = x
            g = paths[:, k]
        return out


def save(model: AdaFoldModel, path: str | Path, extra: Mapping[str, Any] | None = None) -> tuple[Path, Path]:
    """Writes ``path`` (``.safetensors``, the weights) and the JSON config next to it
    (``.json``: ``{"model": config, ...extra}``). Returns both paths."""
    path = Path(path).with_suffix(".safetensors")
    save_weights(model, path, metadata={"config": json.dumps(model.config, sort_keys=True)})
    cfg_path = write_record(path.with_suffix(".json"), {"model": model.config, **dict(extra or {})}, sort_keys=True)
    return path, cfg_path


def load(path: str | Path, device: str | torch.device = "cpu") -> AdaFoldModel:
    """A model from a safetensors checkpoint (the config from the JSON file next to it, or from
    the file's own metadata). Never unpickles. The model is in eval mode."""
    path = Path(path).with_suffix(".safetensors")
    cfg_path = path.with_suffix(".json")
    if cfg_path.exists():
        record = read_record(cfg_path)
        if not isinstance(record.get("model"), dict):
            raise CheckpointError(f"{cfg_path}: not an AdaFold checkpoint record (no 'model' config)")
        cfg = record["model"]
    else:
        from safetensors import safe_open

        if not path.is_file():
            raise CheckpointError(f"{path}: no such checkpoint file")
        try:
            with safe_open(str(path), framework="pt") as f:
                cfg = json.loads((f.metadata() or {})["config"])
        except Exception as err:  # a truncated file, another format, no config
            raise CheckpointError(f"{path}: not an AdaFold checkpoint ({str(err).splitlines()[0]})") from err
    try:
        model = AdaFoldModel(cfg)
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{cfg_path}: not an AdaFold model config ({err})") from err
    load_weights(model, path)
    return model.to(device).eval()
