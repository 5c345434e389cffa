"""File formats read and written by the sources and outputs (images, OBJ)."""
