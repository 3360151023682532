#!/usr/bin/env python3
"""lbmpy reference throughput on a fully periodic empty box (the counterpart of examples/lbm_box.rs).

Measures lbmpy's million lattice updates per second (MLUPS) for a D3Q19 SRT or TRT kernel in
single precision with the in-place AA streaming pattern (two kernels, odd and even time steps),
compiled for the CPU with OpenMP, on N^3 cells with one ghost layer, periodic in x, y and z.

    OMP_NUM_THREADS=2 /tmp/lbmpyvenv/bin/python docs/bench/lbmpy_box.py 256 2 100
    python lbmpy_box.py [N=256] [THREADS=2] [STEPS=100] [--method trt|srt] [--simd none|avx|avx512]
                        [--tau 1.5] [--check] [--show-code]

Setup (outside the repo, not needed by rockvox itself):
    python3 -m venv /tmp/lbmpyvenv && /tmp/lbmpyvenv/bin/pip install -q lbmpy
(on Python 3.11 pip picks lbmpy 2.0 / pystencils 2.0; lbmpy >= 2.1 needs Python >= 3.12.)

Output: a few indented detail lines, then the headline as the last line
    lbmpy <version> D3Q19 <method> f32 aa N=<N> threads=<T> steps=<S>: <MLUPS> MLUPS
with MLUPS = N^3 * steps / seconds / 1e6 over the timed loop (after --warmup untimed steps).

The periodic ghost-layer exchange (lbmpy.advanced_streaming.LBMPeriodicityHandling: numpy slice
copies, single-threaded) runs before every kernel call and is included in the headline MLUPS; a
detail line gives the kernel-only figure and the share of the copies. Correctness: the box starts
from a shear wave u_x = U0 sin(2 pi y / N) plus a small density wave along z; the script prints
the relative change of total mass and the measured vs. analytic decay of the shear wave (the
measured decay is ~1% slower at 12 steps because the run starts from pure equilibrium).
--check (only for N <= 64) also runs an independent numpy float64 D3Q19 collide-and-stream
reference (np.roll streaming) and prints the largest deviation of density and velocity; expect
~1e-7 (float32 rounding), while a missing periodic exchange gives ~1e-2.

Not the same workload as examples/lbm_box.rs: lbmpy runs a dense array without a body force,
rockvox a sparse (indirectly addressed) lattice with a force of 1e-6.
"""
import argparse
import os
import sys
import time


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("n", nargs="?", type=int, default=256, help="box edge in cells (default 256)")
    p.add_argument("threads", nargs="?", type=int, default=2, help="OpenMP threads (default 2)")
    p.add_argument("steps", nargs="?", type=int, default=100, help="timed steps, even (default 100)")
    p.add_argument("--method", choices=["trt", "srt"], default="trt",
                   help="collision operator (default trt, magic number 3/16, as rockvox's default)")
    p.add_argument("--tau", type=float, default=1.5, help="relaxation time; omega = 1/tau (default 1.5)")
    p.add_argument("--simd", choices=["none", "sse", "avx", "avx512"], default="none",
                   help="pystencils intrinsic vectorization (default none: plain C loops, "
                        "compiled -Ofast -march=native, which gcc may auto-vectorize)")
    p.add_argument("--warmup", type=int, default=4, help="untimed warm-up steps, even (default 4)")
    p.add_argument("--check", action="store_true", help="compare with a numpy reference (N <= 64)")
    p.add_argument("--show-code", action="store_true", help="print the generated C of the odd kernel")
    a = p.parse_args()
    if a.steps <= 0 or a.steps % 2 or a.warmup < 0 or a.warmup % 2:
        p.error("steps and warmup must be even (the AA pattern alternates odd and even kernels)")
    if a.threads < 1 or a.n < 4:
        p.error("need threads >= 1 and N >= 4")
    if a.check and a.n > 64:
        p.error("--check runs a numpy reference: use N <= 64")
    return a


ARGS = parse_args()
# OpenMP reads this when the runtime starts (the first kernel call); the kernels also carry
# num_threads(T) in their pragma, so both agree.
os.environ["OMP_NUM_THREADS"] = str(ARGS.threads)

import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402
import pystencils as ps  # noqa: E402
import lbmpy  # noqa: E402
from pystencils import CreateKernelConfig, Target  # noqa: E402
from lbmpy import LBMConfig, LBMOptimisation, LBStencil, Method, Stencil  # noqa: E402
from lbmpy.creationfunctions import create_lb_collision_rule, create_lb_function  # noqa: E402
from lbmpy.macroscopic_value_kernels import macroscopic_values_getter, macroscopic_values_setter  # noqa: E402
from lbmpy.advanced_streaming import LBMPeriodicityHandling, Timestep  # noqa: E402
from lbmpy.relaxationrates import relaxation_rate_from_magic_number  # noqa: E402

PATTERN = "aa"
SIMD_TARGETS = {"sse": Target.X86_SSE, "avx": Target.X86_AVX, "avx512": Target.X86_AVX512}


def kernel_config(simd, threads):
    """pystencils 2.x CreateKernelConfig: f32 arithmetic, OpenMP, optional intrinsics."""
    cfg = CreateKernelConfig(target=SIMD_TARGETS.get(simd, Target.GenericCPU), default_dtype="float32")
    cfg.cpu.openmp.enable = True
    cfg.cpu.openmp.num_threads = threads
    if simd != "none":
        cfg.cpu.vectorize.enable = True
        cfg.cpu.vectorize.assume_inner_stride_one = True
    return cfg


def main():
    a = ARGS
    n, threads, steps = a.n, a.threads, a.steps
    omega = 1.0 / a.tau
    stencil = LBStencil(Stencil.D3Q19)

    # ---- data: one float32 PDF array, SoA layout (fzyx: x fastest), one ghost layer, periodic ----
    dh = ps.create_data_handling(domain_size=(n, n, n), periodicity=(True, True, True),
                                 default_layout="fzyx", default_ghost_layers=1)
    pdfs = dh.add_array("pdfs", values_per_cell=stencil.Q, dtype=np.float32, alignment=64)
    rho_f = dh.add_array("rho", values_per_cell=1, dtype=np.float32)
    vel_f = dh.add_array("vel", values_per_cell=3, dtype=np.float32)

    # ---- LB method and the two AA kernels ----
    lbm_config = LBMConfig(stencil=stencil, method=Method.TRT if a.method == "trt" else Method.SRT,
                           relaxation_rate=omega, compressible=False, zero_centered=True,
                           streaming_pattern=PATTERN)
    lbm_opt = LBMOptimisation(symbolic_field=pdfs)
    cfg = kernel_config(a.simd, threads)
    t_gen = time.perf_counter()
    collision = create_lb_collision_rule(lbm_config=lbm_config, lbm_optimisation=lbm_opt, config=cfg)
    method = collision.method
    kernels = {}
    for t in (Timestep.EVEN, Timestep.ODD):
        lc = LBMConfig(stencil=stencil, method=lbm_config.method, relaxation_rate=omega, compressible=False,
                       zero_centered=True, streaming_pattern=PATTERN, timestep=t, collision_rule=collision)
        kernels[t] = create_lb_function(lbm_config=lc, lbm_optimisation=lbm_opt, config=cfg)
    t_gen = time.perf_counter() - t_gen
    code = kernels[Timestep.ODD].kernel.get_c_code()
    if a.show_code:
        print(code)
    simd_seen = sorted({tok for tok in ("_mm_", "_mm256_", "_mm512_") if tok in code})
    uses_double = "double" in code

    # helper kernels (f32 like the PDFs, not timed): set equilibrium, get rho/u after a given step
    # lbmpy's in-place convention: the state after init counts as "after an EVEN step", so the
    # first kernel run is ODD, then EVEN, ODD, ... (an even count ends on EVEN).
    aux_cfg = CreateKernelConfig(target=Target.GenericCPU, ghost_layers=1, default_dtype="float32")
    rho0 = dh.cpu_arrays["rho"]
    vel0 = dh.cpu_arrays["vel"]
    x = np.arange(n, dtype=np.float64)
    u0, drho0 = 0.01, 1e-3
    # arrays are indexed [x, y, z] (x fastest in memory); broadcastable profiles, no full meshes
    ux_init = u0 * np.sin(2 * np.pi * x / n)[None, :, None]
    rho_init = 1.0 + drho0 * np.sin(2 * np.pi * x / n)[None, None, :]
    rho0[1:-1, 1:-1, 1:-1] = rho_init
    vel0[1:-1, 1:-1, 1:-1, :] = 0.0
    vel0[1:-1, 1:-1, 1:-1, 0] = ux_init
    setter = ps.create_kernel(
        macroscopic_values_setter(method, rho_f.center, vel_f.center_vector, pdfs,
                                  streaming_pattern=PATTERN, previous_timestep=Timestep.EVEN),
        config=aux_cfg).compile()
    getters = {t: ps.create_kernel(
        macroscopic_values_getter(method, rho_f, vel_f, pdfs, streaming_pattern=PATTERN, previous_timestep=t),
        config=aux_cfg).compile() for t in (Timestep.EVEN, Timestep.ODD)}
    periodicity = LBMPeriodicityHandling(stencil, dh, "pdfs", streaming_pattern=PATTERN)

    arr = dh.cpu_arrays["pdfs"]
    setter(pdfs=arr, rho=rho0, vel=vel0)

    def macroscopic(prev):
        getters[prev](pdfs=arr, rho=rho0, vel=vel0)
        return rho0[1:-1, 1:-1, 1:-1].copy(), vel0[1:-1, 1:-1, 1:-1, :].copy()

    def mass():
        # zero-centred storage holds f_i - w_i; right after an EVEN step (or the init) every
        # population of a cell sits in that cell, so the interior sum is the whole mass
        assert prev[0] == Timestep.EVEN
        return n ** 3 + arr[1:-1, 1:-1, 1:-1, :].sum(dtype=np.float64)

    kernel_s = [0.0]
    prev = [Timestep.EVEN]
    rho_a, vel_a = macroscopic(Timestep.EVEN)
    mass0 = mass()
    init_err = max(np.abs(rho_a - rho_init).max(), np.abs(vel_a[..., 0] - ux_init).max())
    amp0 = wave_amplitude(vel_a[..., 0], n)

    def one_step(timed_kernel=False):
        periodicity(prev[0])          # copy what the previous step left at/into the ghost layer
        cur = prev[0].next()
        if timed_kernel:
            t0 = time.perf_counter()
            kernels[cur](pdfs=arr)
            kernel_s[0] += time.perf_counter() - t0
        else:
            kernels[cur](pdfs=arr)
        prev[0] = cur

    for _ in range(a.warmup):
        one_step()
    # the warm-up steps also count for the physics check; the timed loop follows
    t0 = time.perf_counter()
    for _ in range(steps):
        one_step(timed_kernel=True)
    seconds = time.perf_counter() - t0
    assert prev[0] == Timestep.EVEN
    total_steps = a.warmup + steps

    rho_b, vel_b = macroscopic(prev[0])
    mass1 = mass()
    amp1 = wave_amplitude(vel_b[..., 0], n)
    nu = (1.0 / omega - 0.5) / 3.0
    k = 2 * np.pi / n
    decay_theory = np.exp(-nu * k * k * total_steps)
    finite = bool(np.isfinite(arr).all())

    mlups = n ** 3 * steps / seconds / 1e6
    mlups_kernel = n ** 3 * steps / kernel_s[0] / 1e6
    print(f"  pystencils {ps.__version__}, simd={a.simd} (intrinsics in code: {','.join(simd_seen) or 'none'}"
          f"{'; code has double!' if uses_double else ''}), tau={a.tau}, codegen+compile {t_gen:.1f} s")
    print(f"  kernel calls only (no numpy periodic ghost copies): {mlups_kernel:.1f} MLUPS; "
          f"the periodic copies took {100 * (1 - kernel_s[0] / seconds):.1f}% of the timed loop")
    print(f"  relative mass change over {total_steps} steps: {(mass1 - mass0) / mass0:+.3e}; "
          f"shear-wave decay {amp1 / amp0:.6f} vs analytic {decay_theory:.6f} "
          f"(rel. diff {(amp1 / amp0) / decay_theory - 1:+.2e}); init error {init_err:.1e}; "
          f"all finite: {finite}")
    if a.check:
        rho_r, vel_r = numpy_reference(stencil, np.broadcast_to(rho_init, (n, n, n)),
                                       np.broadcast_to(ux_init, (n, n, n)), total_steps)
        print(f"  numpy f64 reference after {total_steps} steps: max|drho| {np.abs(rho_b - rho_r).max():.2e}, "
              f"max|du| {np.abs(vel_b - vel_r).max():.2e} (u0 = {u0}, drho0 = {drho0})")
    # the headline comes last, so `tail -1` or `grep ^lbmpy` picks it
    print(f"lbmpy {lbmpy.__version__} D3Q19 {a.method} f32 {PATTERN} N={n} threads={threads} steps={steps}: "
          f"{mlups:.1f} MLUPS")
    return 0 if finite else 1


def wave_amplitude(ux, n):
    """Amplitude of the sin(2 pi y / N) mode of u_x (projection onto the mode)."""
    s = np.sin(2 * np.pi * np.arange(n) / n)
    return 2.0 * (ux.mean(axis=(0, 2)) * s).sum() / n


def numpy_reference(stencil, rho_init, ux_init, steps):
    """Plain float64 D3Q19 collide-then-stream with np.roll (lbmpy's stencil ordering, textbook
    incompressible equilibrium and TRT/SRT relaxation), to check the AA kernels + periodic handling."""
    c = np.array(stencil, dtype=int)                    # (Q, 3)
    q = stencil.Q
    w = np.array([1 / 3 if not any(d) else 1 / 18 if sum(map(abs, d)) == 1 else 1 / 36 for d in stencil])
    inv = np.array([stencil.index(tuple(-e for e in d)) for d in stencil])
    u = np.zeros(rho_init.shape + (3,))
    u[..., 0] = ux_init

    def feq(rho, u):  # incompressible second-order equilibrium (lbmpy compressible=False)
        cu = np.einsum("qd,...d->...q", c, u)
        uu = (u * u).sum(-1)[..., None]
        return w * (rho[..., None] + 3 * cu + 4.5 * cu * cu - 1.5 * uu)

    f = feq(rho_init, u)
    # TRT: the even part relaxes with omega (shear), the odd part with the magic-number rate
    om_p = 1.0 / ARGS.tau
    om_m = om_p if ARGS.method == "srt" else float(relaxation_rate_from_magic_number(om_p))
    for _ in range(steps):
        rho = f.sum(-1)
        u = np.einsum("...q,qd->...d", f, c)  # incompressible: u = sum f c (rho0 = 1)
        fe = feq(rho, u)
        fp, fm = 0.5 * (f + f[..., inv]), 0.5 * (f - f[..., inv])
        fep, fem = 0.5 * (fe + fe[..., inv]), 0.5 * (fe - fe[..., inv])
        f = f - om_p * (fp - fep) - om_m * (fm - fem)
        for i in range(q):
            f[..., i] = np.roll(f[..., i], shift=tuple(c[i]), axis=(0, 1, 2))
    rho = f.sum(-1)
    u = np.einsum("...q,qd->...d", f, c)
    return rho, u


if __name__ == "__main__":
    sys.exit(main())
