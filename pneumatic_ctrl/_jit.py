"""The one place where numba's compilation options are chosen."""

import numba

#: Compile a scalar model function: no Python objects, cached on disk so a
#: second process reuses the machine code instead of compiling again.
jit = numba.njit(cache=True, nogil=True)
