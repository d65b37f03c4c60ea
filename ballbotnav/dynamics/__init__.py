"""Robot parameters and the 3D ballbot model (paper Sec. II): the generated equations of motion,
RK4."""
