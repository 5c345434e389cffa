"""The core: the paper's method on arrays, knowing nothing of files or YAML."""
