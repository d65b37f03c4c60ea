"""Test support, not part of the runtime pipeline: the MuJoCo model the 3D model is checked
against."""
