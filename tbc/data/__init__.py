"""Datasets: twin episodes of a teacher and a student robot."""

from tbc.data.twins import TwinConfig, TwinDataset, generate_twins

__all__ = ["TwinConfig", "TwinDataset", "generate_twins"]
