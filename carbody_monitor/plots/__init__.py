"""plots room."""
