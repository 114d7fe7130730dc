"""The UniFS model: frequency-grouped VLM, bridge-attention action expert, LVI, MLS, FFR, and the
cached inference engine. Read in this order: inputs, tokenizer, vision, llm, expert, schedule, ffr,
policy, engine, flops."""
from .engine import InferenceEngine
from .ffr import ffr, ffr_index
from .inputs import Observation
from .policy import UniFSPolicy, Unit, build_policy
from .schedule import Latent, Schedule, due_groups

__all__ = [
    "InferenceEngine", "Latent", "Observation", "Schedule", "UniFSPolicy", "Unit",
    "build_policy", "due_groups", "ffr", "ffr_index",
]
