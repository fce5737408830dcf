"""The one place where numba's compilation options are chosen."""

import numba

#: Compile a scalar model function: no Python objects, cached on disk so a
#: second process reuses the machine code instead of compiling again.
#: error_model="numpy": a division by zero gives inf or nan instead of raising,
#: which spares a branch per division (about 30 % of the closed-loop step);
#: the engines check the state for non-finite values after every step.
jit = numba.njit(cache=True, nogil=True, error_model="numpy")


#: The same, inlined into the caller at numba's level: for the closed-loop
#: right-hand side, so the arrays it takes cross no call boundary (each
#: crossing costs atomic reference counting, measured at half the step time).
jit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
