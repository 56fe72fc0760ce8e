"""Pipeline stages of TBC: shared-space fitting from twins, translated episodes (zero-shot, demos), TBC training."""

from tbc.pipeline.demos import DemoSet, generate_demos, make_demo_buffer
from tbc.pipeline.shared_space import fit_shared_space, twin_phase_paths
from tbc.pipeline.tbc_training import tbc_config, train_tbc
from tbc.pipeline.transfer import TranslatedEpisode, Translator, build_translator

__all__ = [
    "DemoSet", "TranslatedEpisode", "Translator", "build_translator", "fit_shared_space", "generate_demos",
    "make_demo_buffer", "tbc_config", "train_tbc", "twin_phase_paths",
]
