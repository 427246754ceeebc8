"""The `dic` command line."""
