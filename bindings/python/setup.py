"""Builds libbtr from the repository's Rust sources and bundles it into the package.

The metadata is in pyproject.toml; this file only declares the library, built by
setuptools-rust as a plain shared library (no Python binding: the package loads it
with ctypes) and copied into the package as btr/libbtr.abi3.so.
"""

import os

from setuptools import setup
from setuptools_rust import Binding, RustExtension

HERE = os.path.dirname(os.path.abspath(__file__))

# The Cargo manifest of the crate whose cdylib is the C library (btr.h's libbtr): the
# C interface crate btr-capi, whose cdylib is libbtr_capi.so. The copy in the package is
# named after the extension below (libbtr.abi3.so), and the loader (btr/_native.py)
# looks for libbtr*.so*.
C_LIBRARY_MANIFEST = os.path.join(HERE, "..", "..", "capi", "Cargo.toml")

if not os.path.exists(C_LIBRARY_MANIFEST):
    raise SystemExit(
        f"{os.path.normpath(C_LIBRARY_MANIFEST)} not found: the btr package is built from a "
        "checkout of the btr repository (pip install ./bindings/python), which holds the "
        "Rust sources of libbtr."
    )

setup(
    rust_extensions=[
        RustExtension(
            "btr.libbtr",
            path=C_LIBRARY_MANIFEST,
            binding=Binding.NoBinding,
            # The library does not link libpython, so one build serves every CPython 3:
            # named libbtr.abi3.so, in a wheel tagged cp38-abi3.
            py_limited_api=True,
            # Cargo.lock as committed: with the crates in the local registry cache the
            # build needs no network (CARGO_NET_OFFLINE=true makes sure).
            cargo_manifest_args=["--locked"],
        )
    ],
    options={"bdist_wheel": {"py_limited_api": "cp38"}},
    zip_safe=False,
)
