"""Gain scheduling with Pinocchio, the `dic` command line, launching and experiments."""
