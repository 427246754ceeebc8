"""What every dic process shares and nothing else: the errors it raises, the exit codes the commands end with, and
the one bounded reader of every YAML file it takes (bounded_yaml)."""
