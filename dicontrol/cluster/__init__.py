"""Work spread over a Dask cluster (a local one, or one already running): which code a process runs, which
workers may take work, and the loop that hands it out and gathers it (`dic study`, `dic report`)."""
