"""Build step for the one compiled part: the simulator's step loop (termesc/simulate/_buildloop.c).

Everything else about the package is in pyproject.toml. The extension is optional: where it
cannot be compiled, installation goes on and the simulator runs its Python loop, which gives the
same results more slowly.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "termesc.simulate._buildloop",
            sources=["termesc/simulate/_buildloop.c"],
            extra_compile_args=["-O2"],
            optional=True,
        )
    ]
)
