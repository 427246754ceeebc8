"""`dic import-model`: a published arm (URDF or MJCF) read once into one MJCF that MuJoCo and Pinocchio both
load, and its settings file, so that every command runs on it as on a catalogue arm."""
