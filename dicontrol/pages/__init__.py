"""The project's pages: the measured numbers they quote, rendered from the committed result files."""
