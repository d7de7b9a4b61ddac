"""Built-in ascent profiles (TOML), loaded by name: ``--profile paper``."""
