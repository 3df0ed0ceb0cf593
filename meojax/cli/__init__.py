"""The `meojax` command."""
