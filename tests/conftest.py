import os

os.environ.setdefault("MPLBACKEND", "Agg")
# no background -O1 builds of the OCP libraries during the suite: they would compete for the
# two cores with the tests (the upgrade itself is tested with its own cache in
# tests/test_fast_derivatives.py)
os.environ.setdefault("CYCLO_OCP_JIT_UPGRADE", "0")
# -O0 for every compiled function of the suite (the MPC's model Jacobian defaults to -O1, which
# takes about 17 s to compile for the 758-term CP surrogate against 3.5 s at -O0); no test
# times anything, and the flags themselves are tested with explicit values
os.environ.setdefault("CYCLO_OCP_JIT_FLAGS", "-O0")
