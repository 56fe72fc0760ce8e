"""tbc.controllers."""
