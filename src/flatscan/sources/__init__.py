"""Front ends: range captures and mesh files, each turned into the core's ``Surface``."""
