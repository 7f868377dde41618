"""The particle core: the particle arrays, kernels, pair lists, the SPH operators, the stress kinematics and rigid walls."""
