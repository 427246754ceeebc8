"""What every dic process shares and nothing else: the errors it raises and the exit codes the commands end with."""
