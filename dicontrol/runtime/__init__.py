"""What every part's process does around its loop: joining the arm and its lifecycle, refusing and counting bad
input, logging onto the bus, its scheduling (priority, cores), its loop statistics and its hop-by-hop trace."""
