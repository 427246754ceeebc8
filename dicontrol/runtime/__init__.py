"""What every part's process does around its loop: joining the arm and its lifecycle, refusing and counting bad
input, and logging onto the bus."""
