"""The command line's options, declared once: parsed from flags, read from options files and study files by the
same declarations, and turned into a SystemConfig. Below the commands (dicontrol.cli) and the studies."""
