"""reproduction stage."""
