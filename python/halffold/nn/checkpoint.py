"""Checkpoints without pickles: a module's weights in a safetensors file and what rebuilds it in a
JSON record beside it. Every checkpoint of the project (AdaFold's model, SB3 policies, DDPG-Critic's
critic) is written and read here; a missing or damaged file raises :class:`CheckpointError` naming it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["CheckpointError", "save_weights", "load_weights", "write_record", "read_record"]


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable, or of another format."""


def save_weights(module: Any, path: str | Path, metadata: Mapping[str, str] | None = None) -> Path:
    """Writes ``module``'s weights (a ``torch.nn.Module``) to the safetensors file ``path``; shared
    tensors are written once (``safetensors.torch.save_model``)."""
    from safetensors.torch import save_model

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_model(module, str(path), metadata=dict(metadata) if metadata else None)
    return path


def load_weights(module: Any, path: str | Path, device: str = "cpu") -> Any:
    """Copies the weights of the safetensors file ``path`` into ``module`` (strict: every tensor
    present and of the right shape); returns the module."""
    from safetensors.torch import load_model

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        load_model(module, str(path), strict=True, device=device)
    except (OSError, RuntimeError, ValueError) as err:
        raise CheckpointError(f"{path}: not a checkpoint of this model ({str(err).splitlines()[0]})") from err
    except Exception as err:  # safetensors' own errors (a truncated or non-safetensors file)
        raise CheckpointError(f"{path}: not a safetensors file ({str(err).splitlines()[0]})") from err
    return module


def write_record(path: str | Path, record: Mapping[str, Any], *, sort_keys: bool = False) -> Path:
    """Writes ``record`` as indented JSON (one trailing newline) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(dict(record), indent=2, sort_keys=sort_keys) + "\n")
    return path


def read_record(path: str | Path, format: str | None = None) -> dict[str, Any]:
    """The JSON record at ``path``; with ``format``, its ``format`` field must equal it."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint record")
    try:
        record = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: not a JSON checkpoint record ({err})") from err
    if not isinstance(record, dict):
        raise CheckpointError(f"{path}: a checkpoint record is a JSON object, got {type(record).__name__}")
    if format is not None and record.get("format") != format:
        raise CheckpointError(f"{path}: checkpoint format {record.get('format')!r}, expected {format!r}")
    return record
