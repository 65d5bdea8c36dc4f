"""onboard room."""
