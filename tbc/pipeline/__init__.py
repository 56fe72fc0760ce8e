"""Pipeline stages of TBC: shared-space fitting from twins, translated episodes (zero-shot, demos)."""

from tbc.pipeline.shared_space import fit_shared_space
from tbc.pipeline.transfer import TranslatedEpisode, Translator, build_translator

__all__ = ["TranslatedEpisode", "Translator", "build_translator", "fit_shared_space"]
