"""Pieces shared by every dic process: the wire protocol and keys, the configuration and its defaults, the arms
(catalogue, arm files, models), the impairments and surfaces, errors, and loop statistics."""
