"""CasADi functions and NLP solvers compiled to C, cached by content.

``compiled_function`` / ``compiled_nlpsol``: CasADi C code generation compiled by the system C
compiler (``CC``, default ``gcc``) into a shared library cached by content in
``cosim.core.cache_dirs.cache_dir("jit")`` (``$COSIM_JIT_CACHE``, default ``~/.cache/cosim/jit``):
<sha256 of the C source, flags, compiler and CasADi version>.so, or for a whole NLP solver
nlp-<sha256 of the serialized NLP, plugin, CasADi version>.so; a second build of the same NLP
loads the library without generating code again.
"""
from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from cosim.core.cache_dirs import cache_dir
from cosim.core.progress import phase

log = logging.getLogger("cosim")

#: flags of the shared libraries (O1: compile time of the generated NLP code grows fast with O2+)
JIT_FLAGS = ("-O1", "-shared", "-fPIC")


def jit_cache_dir() -> Path:
    """Directory of the compiled NLP libraries: ``cosim.core.cache_dirs.cache_dir("jit")``."""
    return cache_dir("jit")


def _compiler() -> str:
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise ValueError(f"jit = true needs a C compiler: '{cc}' not found (set CC)")
    return cc


def compile_c(source: str, lib: Path | None = None) -> Path:
    """Shared library of C ``source``, compiled once per content into ``jit_cache_dir()`` (or
    into ``lib`` when given: a name the caller derived from what the source is made from)."""
    cc = _compiler()
    key = "\0".join([source, cc, *JIT_FLAGS, ca.__version__])
    cache = jit_cache_dir()
    lib = cache / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.so" if lib is None else lib
    if lib.exists():
        return lib
    cache.mkdir(parents=True, exist_ok=True)
    with phase(f"compiling the NLP functions with {cc} (once; cached)"), \
            tempfile.TemporaryDirectory(dir=cache) as tmp:
        src, out = Path(tmp) / "nlp.c", Path(tmp) / "nlp.so"
        src.write_text(source)
        r = subprocess.run([cc, *JIT_FLAGS, str(src), "-o", str(out), "-lm"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"compiling the NLP functions failed: {r.stderr.strip()[-500:]}")
        os.replace(out, lib)                 # atomic: a concurrent build finds whole files only
    log.info("compiled NLP functions into %s", lib)
    return lib


def compiled_function(f: ca.Function) -> ca.Function:
    """``f`` as C code compiled into the cache and loaded back (same name, inputs, outputs)."""
    cg = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
    cg.add(f)
    return ca.external(f.name(), str(compile_c(cg.dump())))


def _oracle(nlp: dict) -> ca.Function:
    """The NLP's objective and constraints as one function of (x, p)."""
    return ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])


def nlp_digest(nlp: dict, plugin: str) -> str:
    """The cache key of ``compiled_nlpsol``: sha256 (32 hex digits) of the serialized oracle
    (objective and constraints as functions of x and p: every constant baked into them, e.g.
    a constant weight matrix, and the parameter layout, e.g. scheduled weights), the plugin
    and the CasADi version."""
    key = _oracle(nlp).serialize()
    return hashlib.sha256("\0".join([key, plugin, ca.__version__]).encode()).hexdigest()[:32]


def compiled_nlpsol(name: str, plugin: str, nlp: dict, opts: dict) -> ca.Function:
    """``ca.nlpsol(name, plugin, nlp, opts)`` with the NLP's functions (objective, constraints,
    their derivatives) generated as C, compiled and loaded from the library.  The library is
    found by the NLP's content (the serialized objective / constraint function and the plugin),
    so a cached NLP skips the symbolic derivatives and the code generation."""
    oracle = _oracle(nlp)
    lib = jit_cache_dir() / f"nlp-{nlp_digest(nlp, plugin)}.so"
    if not lib.exists():
        solver = ca.nlpsol(name, plugin, nlp, opts)
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(oracle)                      # what generate_dependencies writes, without a file
        for f in solver.get_function():     # nlp_f, nlp_g, nlp_grad_f, nlp_jac_g, nlp_hess_l...
            cg.add(solver.get_function(f))
        compile_c(cg.dump(), lib)
    return ca.nlpsol(name, plugin, str(lib), opts)
