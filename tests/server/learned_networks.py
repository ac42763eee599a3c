"""Network files for the console's tests: the hand-tuned networks with their numbers
changed, standing in for learned ones (same inputs, outputs and rules), with a fit report
as ``nfnav train`` writes one."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from core.fuzzy import TSNetwork, load_network, network_to_dict, save_network
from core.learn import FitReport
from core.nav.params import load_bbfh_params

__all__ = ["HAND", "document", "learned_file", "perturbed", "report"]

HAND = load_bbfh_params().behaviour_files


def perturbed(name: str, consequent: float = 0.5, premise: float = 1.1) -> TSNetwork:
    """The hand-tuned ``name`` network with its consequents and premises scaled: a
    stand-in for a learned one (same inputs, outputs and rules, other numbers)."""
    net = load_network(HAND[name])
    out = net.with_parameters(premise * net.premise_vector(), consequent * net.consequent_vector())
    return TSNetwork(out.name, out.inputs, out.outputs, out.rules, "perturbed", net.version + 1)


def report(net: TSNetwork) -> FitReport:
    n = len(net.outputs)
    return FitReport(
        "hybrid",
        tuple(net.outputs),
        {
            "train": {"before": (4.0,) * n, "after": (2.0,) * n},
            "held_out": {"before": (4.5,) * n, "after": (2.5,) * n},
        },
        pairs=100,
        train_pairs=80,
        held_out_pairs=20,
        demo_s=10.0,
        demos=("demo.mcap",),
    )


def learned_file(path: Path, name: str = "goal_seeking") -> Path:
    net = perturbed(name)
    save_network(net, path, fit=report(net).to_dict())
    return path


def document(name: str = "goal_seeking") -> dict[str, Any]:
    net = perturbed(name)
    return {**network_to_dict(net), "fit": report(net).to_dict()}
