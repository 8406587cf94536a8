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


# The longest modules first: pytest-xdist hands tests out in collection order, so a long
# solve collected last leaves the other worker idle at the end (measured on a clean clone
# with an empty JIT cache: the two workers' CPU added up to 393 s in 239 s of wall time).
_LONG_FIRST = ("test_solve.py", "test_examples.py", "test_classic_ocps.py", "test_validation.py",
               "test_mpc.py", "test_study.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(_LONG_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
