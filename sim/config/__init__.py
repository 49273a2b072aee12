"""Scene input: frozen, validated parameter sections loaded from TOML, and release schedules."""
