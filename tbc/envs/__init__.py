"""tbc.envs."""
