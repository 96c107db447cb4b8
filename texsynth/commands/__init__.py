"""Subcommands of the texsynth CLI, one module each."""
