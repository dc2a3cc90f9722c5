"""The paper's numbers, in one place (AdaFold, SPEC §5): Table I, its ordering and the perception
table. The bench's summary, its leaderboard and the perception table read them from here."""

from __future__ import annotations

__all__ = ["TABLE1", "ORDER", "PERCEPTION"]

#: Table I (simulation, final IoU, mean ± std): 1 cloth, N = 10 cloths.
TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "Random": {"training": (0.39, 0.14), "random": (0.40, 0.17)},
    "Triangular": {"training": (0.41, 0.00), "random": (0.41, 0.02)},
    "DDPG-Critic": {"training": (0.49, 0.09), "random": (0.48, 0.09)},
    "AdaFold-OL": {"training": (0.53, 0.17), "random": (0.48, 0.16)},
    "AdaFold-NL": {"training": (0.57, 0.08), "random": (0.57, 0.09)},
    "AdaFold": {"training": (0.83, 0.09), "random": (0.78, 0.11)},
}

#: Table I's ordering: (better, worse) pairs, and pairs it finds about equal.
ORDER: dict[str, list[tuple[str, str]]] = {
    "above": [
        ("AdaFold", "AdaFold-NL"),
        ("AdaFold", "AdaFold-OL"),
        ("AdaFold", "DDPG-Critic"),
        ("AdaFold-NL", "Triangular"),
        ("AdaFold-OL", "Triangular"),
        ("DDPG-Critic", "Triangular"),
        ("AdaFold-Oracle", "AdaFold"),
    ],
    "equal": [("Triangular", "Random")],
}

#: The perception table (MAE of the estimated fold IoU): representation -> camera set-up -> MAE.
PERCEPTION: dict[str, dict[str, float]] = {
    "none": {"front": 0.39, "back": 0.15, "both": 0.21},
    "labels": {"front": 0.09, "back": 0.09, "both": 0.04},
}
