"""Build step for the compiled parts: the simulator's step loop (termesc/simulate/_buildloop.c)
and the split chances' passes (termesc/search/optimize/_passes.c).

Everything else about the package is in pyproject.toml. The extensions are optional: where one
cannot be compiled, installation goes on and its Python twin runs, which gives the same results
more slowly.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "termesc.simulate._buildloop",
            sources=["termesc/simulate/_buildloop.c"],
            extra_compile_args=["-O2"],
            optional=True,
        ),
        # the split chances' passes over a DAG; no fused multiply-adds, so the sums are
        # Python's to the last bit
        Extension(
            "termesc.search.optimize._passes",
            sources=["termesc/search/optimize/_passes.c"],
            extra_compile_args=["-O2", "-ffp-contract=off"],
            optional=True,
        ),
    ]
)
