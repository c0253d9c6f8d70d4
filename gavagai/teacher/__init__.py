"""teacher stage."""

from gavagai.teacher.generate import random_spec, random_spec_toml

__all__ = ["random_spec", "random_spec_toml"]
