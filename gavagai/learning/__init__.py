"""learning stage."""
