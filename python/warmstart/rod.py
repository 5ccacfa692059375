"""The XPBD Cosserat rod simulator (adapters/rod): warmstart.rod.Simulator and its StepSummary,
and the learned guess's training data (generate, load_dataset) as numpy arrays."""
from ._core import rod as _rod

Simulator = _rod.Simulator
StepSummary = _rod.StepSummary
generate = _rod.generate
load_dataset = _rod.load_dataset

__all__ = ["Simulator", "StepSummary", "generate", "load_dataset"]
