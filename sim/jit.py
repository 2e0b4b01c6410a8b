"""The ways kernels are compiled (numba, cache=True, never fastmath: it breaks bitwise replay).

`kernel` is for functions that run once per call or per step and may allocate. `helper` is for
small functions called once per disk or per contact: numba increfs and decrefs every array
argument of a call it does not inline, with atomic operations that cost about 80 ns per call
here (measured: a per-disk helper went from 45 to 5.6 us for 512 disks). Helpers allocate
nothing, so they are compiled without reference counting (numba's `_nrt=False`). `inlined`
is a helper that numba writes into its caller.
"""
from numba import njit

# error_model="numpy": a division by zero gives inf or nan instead of raising, so numba leaves
# out the test for a zero divisor that it puts before every division (a branch in every contact
# force, which also keeps LLVM from vectorising a loop). Every divisor in the time step is
# nonzero by construction (a pair's distance is checked against max_overlap first, k_s before
# the Coulomb cap divides by it, a tap's omega when the tap is made or read from a checkpoint), and the results are the
# same bit for bit; sim.step.contact_table, which may see any state, tests its one divisor.
kernel = njit(cache=True, error_model="numpy")
helper = njit(cache=True, _nrt=False, error_model="numpy")
# For pieces of a per-pair or per-disk loop that two loops share: numba inlines them into the
# caller's own code, so each loop compiles as if they were written out in it. Left to LLVM, a
# wall helper called per disk stayed a call: the step ran at 0.52-0.64x (bench --compare).
inlined = njit(cache=True, _nrt=False, inline="always", error_model="numpy")
