"""numba kernels: one decorator (jit), the index constants of the kernel arrays (layout), force, energy and
stepping kernels of the booms, the membrane and the RATTLE constraints."""
