"""Generated C against the interpreter: catalog Functions, the C library, the cache, fallbacks.

STYLE.md "every compiled artifact checked against the interpreter": every
catalog Function compiled (values on random inputs over the seeds' domains,
and Jacobians through ``Function.jacobian()``), the example program built with
make from ``slipoc codegen``'s output and compared with Python to 1e-12.
Tolerance: ``|c - py| <= 1e-12 max(1, |py|)`` (round-off of a different
evaluation order; both are the same expression graph).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import warnings

import casadi as ca
import numpy as np
import pytest

from slipoc.codegen import (
    FastCall,
    cache_key,
    compilation_enabled,
    compile_function,
    compiled_map,
    compiler,
)
from slipoc.codegen import compile as cg_compile
from slipoc.export import catalog, library
from slipoc.export.command import add_subparser, run

needs_cc = pytest.mark.skipif(
    not compilation_enabled(),
    reason="no C compiler on this machine (set CC), or SLIPOC_NO_COMPILE is set",
)
TOL = 1e-12
N_RANDOM = 64
#: Jacobian libraries above this size take 10-100 s to compile at -O3: checked only with
#: SLIPOC_FULL_CODEGEN_TESTS=1 (their values, and the return maps' A and B, always are).
JAC_MAX_INSTRUCTIONS = 20_000
#: Functions above this size (the walking maps: ~20k instructions, 12 s to compile) are
#: checked through their single-call library only; the batched library is the same code.
MAP_MAX_INSTRUCTIONS = 5_000
#: The walking maps' Jacobians (~200k instructions) take 1.5-3 min each at -O3.
HUGE_INSTRUCTIONS = 100_000


def _close(got, ref):
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    assert got.shape == ref.shape
    both_nan = np.isnan(got) & np.isnan(ref)
    err = np.where(both_nan, 0.0, np.abs(got - ref) / np.maximum(1.0, np.abs(ref)))
    return float(np.max(err, initial=0.0))


def _outputs(f, args):
    return [np.array(o) for o in f.call([ca.DM(a) for a in args])]


@pytest.mark.slow
def test_catalog_has_the_issue_names_and_documents_every_argument():
    for n in (
        "slip_stance_damped",
        "slip_apex_to_apex_damped",
        "slip_return_map_damped",
        "slip_stance_rhs",
        "bslip_rhs",
    ):
        assert n in catalog.names()
    rm = catalog.get("slip_return_map_damped")
    assert rm.name_out() == ["apex_next", "A", "B"]
    for n in catalog.names():
        f = catalog.get(n)
        assert f.name() == n
        doc = library.argument_doc(n)
        text = "\n".join(doc)
        assert "undocumented" not in text and "[?" not in text and "?]" not in text, n
        # One element line per value, each with its unit.
        elements = [s for s in doc if re.match(r"\s*\[\d+\] ", s)]  # "[3] name  [unit]"
        assert len(elements) == sum(f.nnz_in(i) for i in range(f.n_in())) + sum(
            f.nnz_out(i) for i in range(f.n_out())
        ), n


def test_samples_are_inside_seed000_domain_and_finite():
    c = catalog.ankarali2010_cases(np.random.default_rng(1), 200)
    assert np.all((c["apex_height"] >= 1.15) & (c["apex_height"] <= 1.75))
    assert np.all((c["apex_speed"] >= 1.0) & (c["apex_speed"] <= 5.0))
    assert np.all((c["p"][1] >= 250) & (c["p"][1] <= 2000))
    zeta = c["p"][3] / (2 * np.sqrt(c["p"][0] * c["p"][1]))
    assert np.all((zeta >= 0) & (zeta <= 0.5))
    f = catalog.get("slip_return_map_damped").map(200)
    nxt = np.array(f(*catalog.sample("slip_return_map_damped", 200, 1))[0])
    assert np.mean(np.isfinite(nxt)) > 0.9  # near-neutral angles: most strides complete


#: Entries whose C takes minutes to compile on a fresh cache (the generated N = 10 OCP: an
#: SQP with its QP solver, 1.5-2.5 min): checked in the slow pass that .ci/run also runs.
SLOW_TO_COMPILE = {"slip_ocp_damped_10"}


@needs_cc
@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TO_COMPILE else n
        for n in catalog.names()
    ],
)
def test_compiled_matches_interpreted(name):
    f = catalog.get(name)
    full = os.environ.get("SLIPOC_FULL_CODEGEN_TESTS") == "1"
    if f.n_instructions() > HUGE_INSTRUCTIONS and not full:
        pytest.skip(
            f"{name}: {f.n_instructions()} instructions take minutes to compile; "
            "checked with SLIPOC_FULL_CODEGEN_TESTS=1 (its values are tested "
            "interpreted in test_walking_maps.py)"
        )
    decision = catalog.entry(name).decision  # a controller: one case per call, no Jacobian
    large = decision or f.n_instructions() > MAP_MAX_INSTRUCTIONS
    with_jac = not decision and (
        full or (not large and f.jacobian().n_instructions() <= JAC_MAX_INSTRUCTIONS)
    )
    g = compile_function(f, jacobian=with_jac)
    assert g.is_a("External"), "compilation fell back to the interpreter"
    args = catalog.sample(name, N_RANDOM, seed=11)
    ref = _outputs(f.map(N_RANDOM), args)
    if large and (decision or not full):  # the single-call library, column by column
        cols = [_outputs(g, [a[:, j] for a in args]) for j in range(N_RANDOM)]
        got = [np.hstack([c[i] for c in cols]) for i in range(f.n_out())]
    else:
        got = _outputs(compile_function(f.map(N_RANDOM)), args)
    single = _outputs(g, [a[:, 3] for a in args])  # the single-call library, too
    for i, (r, c) in enumerate(zip(ref, got, strict=True)):
        assert _close(c, r) <= TOL, (name, f.name_out(i))
        cols = f.size2_out(i)  # a mapped output stacks the N results side by side
        assert _close(single[i], r[:, 3 * cols : 4 * cols]) <= TOL, (name, f.name_out(i))
    if not with_jac:
        return
    Ji, Jc = f.jacobian(), g.jacobian()
    assert Jc.is_a("External")  # jac_<name> from the library, not finite differences
    for j in range(6):
        x = [a[:, j] for a in args]
        nominal = [np.zeros(f.size_out(i)) for i in range(f.n_out())]
        for k, (r, c) in enumerate(
            zip(_outputs(Ji, x + nominal), _outputs(Jc, x + nominal), strict=True)
        ):
            assert _close(c, r) <= TOL, (name, Ji.name_out(k))


@needs_cc
def test_example_program_matches_python(tmp_path):
    names = [
        "slip_stance_damped",
        "slip_return_map_damped",
        "slip_apex_to_apex_damped",
        "bslip_rhs",
    ]
    lib = library.write_library(names, tmp_path / "lib")
    for fname in (
        "Makefile",
        "CMakeLists.txt",
        "example.c",
        "slip_stance_damped_rt.h",
        "slip_stance_damped.h",
        "slip_stance_damped.c",
    ):
        assert (lib.out / fname).exists()
    library.build(lib.out)
    assert (lib.out / "libslipoc_gen.a").exists() and (lib.out / "libslipoc_gen.so").exists()
    # Nominal (built-in) inputs against expected.txt, written from the interpreter.
    got, times = library.run_example(lib.out, 1000)
    assert set(times) == set(names)
    for line in (lib.out / "expected.txt").read_text().splitlines()[1:]:
        fn, out, i, v = line.split()
        assert _close(got[fn][out][int(i)], float(v)) <= TOL, (fn, out, i)
    # Random inputs through the INPUTS file, several points.
    for seed in (5, 6, 7):
        values = {n: [a[:, 0] for a in catalog.sample(n, 1, seed)] for n in names}
        path = lib.out / f"inputs_{seed}.txt"
        path.write_text(library.inputs_text(names, values))
        got, _ = library.run_example(lib.out, 3, path.name)
        for n in names:
            for out, ref in library.evaluate(n, values[n]).items():
                assert _close(got[n][out], ref) <= TOL, (seed, n, out)


@needs_cc
@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_build_of_the_library(tmp_path):
    lib = library.write_library(["slip_stance_rhs"], tmp_path / "lib")
    build = tmp_path / "build"
    env = {**os.environ, "CC": compiler()}
    subprocess.run(
        ["cmake", "-S", str(lib.out), "-B", str(build)], check=True, capture_output=True, env=env
    )
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    out = subprocess.run(
        [str(build / "example"), "10"], check=True, capture_output=True, text=True
    ).stdout
    got, _ = library.parse_example_output(out)
    ref = library.evaluate("slip_stance_rhs", catalog.nominal("slip_stance_rhs"))
    assert _close(got["slip_stance_rhs"]["xs_dot"], ref["xs_dot"]) <= TOL


def _parse(argv):
    p = argparse.ArgumentParser(prog="slipoc")
    add_subparser(p.add_subparsers(dest="command", required=True))
    return p.parse_args(argv)


def test_command_list_write_and_errors(tmp_path, capsys):
    assert run(_parse(["codegen", "--list"])) == 0
    assert "slip_return_map_damped" in capsys.readouterr().out
    assert run(_parse(["codegen", "nope", "--out", str(tmp_path)])) == 2
    assert "unknown" in capsys.readouterr().err
    assert run(_parse(["codegen", "slip_stance_rhs"])) == 2  # no --out
    assert run(_parse(["codegen", "--out", str(tmp_path)])) == 2  # no NAME
    args = _parse(["codegen", "slip_stance_rhs", "bslip_rhs", "--out", str(tmp_path / "o")])
    assert args.func is run and run(args) == 0
    assert (tmp_path / "o" / "bslip_rhs_rt.h").exists()


def _fresh_function(c: float) -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("fresh", [x], [ca.sin(x) * c + ca.sumsqr(x)], ["x"], ["y"])


def test_cache_key_is_content_flags_and_layout():
    from slipoc.maps.running_stance import stance_function

    # Rebuilt from scratch: same content, same key; changed content: new key.
    assert cache_key(stance_function("damped")) == cache_key(stance_function("damped"))
    assert cache_key(_fresh_function(1.0)) != cache_key(_fresh_function(2.0))
    f = _fresh_function(3.0)
    assert cache_key(f) != cache_key(f, ("-O2", "-fPIC", "-shared"))
    assert cache_key(f) != cache_key(f, jacobian=True)


@needs_cc
def test_cache_hit_loads_without_compiling(tmp_path, monkeypatch):
    monkeypatch.setenv("SLIPOC_CACHE_DIR", str(tmp_path))
    f = _fresh_function(4.0)
    g = compile_function(f)
    assert g.is_a("External") and len(list(tmp_path.glob("fresh_*.so"))) == 1
    assert compile_function(f) is g  # in-process: a dictionary look-up
    monkeypatch.setattr(cg_compile, "_loaded", {})

    def no_compiler(*a, **k):
        raise AssertionError("the cache hit ran the compiler")

    monkeypatch.setattr(cg_compile.subprocess, "run", no_compiler)
    h = compile_function(_fresh_function(4.0))  # a new process would see only the file
    assert h.is_a("External")
    assert _close(np.array(h([0.3, -0.2])), np.array(f([0.3, -0.2]))) <= TOL


@pytest.mark.parametrize("how", ["missing CC", "empty PATH", "failing compiler"])
def test_no_compiler_warns_and_returns_the_interpreted_function(tmp_path, monkeypatch, how):
    monkeypatch.setenv("SLIPOC_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("SLIPOC_NO_COMPILE", raising=False)
    if how == "missing CC":
        monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
        match = "not found"
    elif how == "empty PATH":
        monkeypatch.delenv("CC", raising=False)
        monkeypatch.setenv("PATH", "")
        match = "no C compiler"
    else:
        false = shutil.which("false")
        if false is None:
            pytest.skip("no 'false' program to stand in for a failing compiler")
        monkeypatch.setenv("CC", false)
        match = "failed"
    f = _fresh_function(5.0 + len(how))
    with pytest.warns(RuntimeWarning, match=match):
        g = compile_function(f)
    assert g is f
    assert float(g([1.0, 2.0])[0]) == float(f([1.0, 2.0])[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fc = FastCall(f, compiled=True)  # the fast path degrades the same way
    assert fc([1.0, 2.0])[0][0] == float(f([1.0, 2.0])[0])


@needs_cc
def test_public_api_compiled_maps_and_thread_batches():
    import slipoc

    leg = slipoc.SLIP(m=1.0, k=1000.0, l0=1.0, b=2.0)
    for method_fn, name in (
        (leg.stance_map, "slip_stance_damped"),
        (leg.return_map, "slip_return_map_damped"),
        (leg.apex_map, "slip_apex_to_apex_damped"),
    ):
        g = method_fn("damped", compiled=True)
        assert g.is_a("External") and g.name() == name
        x = catalog.nominal(name)
        for r, c in zip(_outputs(catalog.get(name), x), _outputs(g, x), strict=True):
            assert _close(c, r) <= TOL
    f = catalog.get("slip_return_map_damped")
    args = catalog.sample("slip_return_map_damped", 96, seed=2)
    serial = _outputs(compiled_map(f, 96), args)
    threads = _outputs(compiled_map(f, 96, "thread", 2), args)
    for s, t in zip(serial, threads, strict=True):
        assert _close(t, s) == 0.0


@needs_cc
def test_fastcall_named_views_and_clone():
    fc = FastCall(catalog.get("slip_return_map_damped"), compiled=True)
    assert fc.function.is_a("External")
    x, params, inputs = catalog.nominal("slip_return_map_damped")
    fc.input("apex")[:] = x
    fc.input("params")[:] = params
    fc.input("inputs")[:] = inputs
    fc.call_inplace()
    A = fc.output("A")
    assert A.shape == (2, 2)
    ref = _outputs(catalog.get("slip_return_map_damped"), [x, params, inputs])
    assert _close(A, ref[1]) <= TOL
    other = fc.clone()
    assert other.inputs[0] is not fc.inputs[0]
    assert _close(other(x, params, inputs)[0], ref[0].ravel()) <= TOL
