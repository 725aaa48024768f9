"""The CA world without a simulation framework: scenarios, the world and its step, observations (numpy;
``jit`` brings numba when installed)."""
