"""Configuration: YAML loading that avoids YAML 1.1 traps, and typed validation."""

from flatscan.config.loader import load_yaml, loads_yaml
from flatscan.config.schema import ConfigError, Problem, Problems

__all__ = ["ConfigError", "Problem", "Problems", "load_yaml", "loads_yaml"]
