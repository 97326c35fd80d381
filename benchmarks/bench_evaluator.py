"""Evaluator throughput on the PA10 paper scene: fast, reference, and a plain loop.

Configurations per second for batches of N = 1, 64, 512, 4096 random
configurations within the joint limits (seed 0), for

- ``fast``: the numba backend through ``Evaluator.evaluate`` (everything included),
  on one thread and on all cores;
- ``fast closed-form SVD``: the same with ``closed_form=True`` (singular values of
  the two-column avoidance matrices in closed form instead of Jacobi sweeps);
- ``reference``: the Pinocchio + Coal + numpy backend;
- ``loop``: what a user would write without multipreview: per configuration,
  Pinocchio's ``computeJointJacobians`` and ``getFrameJacobian`` for every link
  tip, numpy's SVD of ``M_i`` (Eq. 24), and ``pinocchio.computeDistances`` on a
  GeometryModel of the link capsules and the scene.

Cold and warm first calls are timed in fresh processes: cold with an empty numba
cache (compilation), warm with the cache just written.

Usage: ``python benchmarks/bench_evaluator.py [--quick] [--baseline OLD.json]``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import coal
import numba
import numpy as np
import pinocchio as pin

from _common import arguments, finish, print_table, time_call
from multipreview.evaluator import link_shapes, make_evaluator
from multipreview.paper import PA10_PAPER
from multipreview.scene import load_scene

SIZES = (1, 64, 512, 4096)


def plain_loop(robot, task, scene):
    """S for each configuration with Pinocchio, Coal (through Pinocchio) and numpy."""
    model = robot.model
    data = model.createData()
    geom = pin.GeometryModel()
    links = []
    for s in link_shapes(robot):
        links.append(
            geom.addGeometryObject(pin.GeometryObject(s.name, s.joint, s.placement, s.geometry))
        )
    obstacles = [
        geom.addGeometryObject(pin.GeometryObject(o.name, 0, o.placement, o.coal_geometry()))
        for o in scene.shapes
    ]
    for a in links:
        for b in obstacles:
            geom.addCollisionPair(pin.CollisionPair(a, b))
    gdata = pin.GeometryData(geom)
    link_of_pair = [link_shapes(robot)[a].link for a in links for _ in obstacles]
    rows = task.rows
    d_s = scene.safety_distance
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def evaluate(Q: np.ndarray) -> np.ndarray:
        out = np.empty(len(Q))
        for k, q in enumerate(Q):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            J = np.array(
                [pin.getFrameJacobian(model, data, f, frame)[rows] for f in robot.tip_frame_ids]
            )
            P = np.eye(robot.nq) - np.linalg.pinv(J[-1]) @ J[-1]
            amsi = 0.0
            for i in range(robot.nq - 1):
                s = np.linalg.svd(J[i] @ P, compute_uv=False)
                nz = s[s > 1e-9 * max(1.0, s[0])]
                amsi += float(np.prod(nz)) if nz.size else 0.0
            pin.updateGeometryPlacements(model, data, geom, gdata)
            pin.computeDistances(geom, gdata)
            d = np.full(robot.nq - 1, np.inf)
            for p, res in enumerate(gdata.distanceResults):
                d[link_of_pair[p]] = min(d[link_of_pair[p]], res.min_distance)
            phi = -1000.0 * ((d_s - np.minimum(d, d_s)) / d_s) ** 2
            out[k] = amsi * (1.0 + phi.min() / 1000.0)
        return out

    return evaluate


FIRST_CALL = """
import time, numpy as np
t0 = time.perf_counter()
from multipreview.evaluator import make_evaluator
from multipreview.paper import PA10_PAPER
from multipreview.scene import load_scene
robot = PA10_PAPER.robot()
ev = make_evaluator(robot, PA10_PAPER.task, load_scene("pa10-paper"), "fast")
t1 = time.perf_counter()
ev.evaluate(np.zeros(7))
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def first_call(cache_dir: str) -> tuple[float, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL], env=env, capture_output=True, text=True, check=True
    )
    setup, call = (float(x) for x in out.stdout.split())
    return setup, call


def main() -> None:
    args = arguments(__doc__, "short timings (for tests)")
    min_time = 0.05 if args.quick else 0.5
    sizes = SIZES[:2] if args.quick else SIZES

    robot = PA10_PAPER.robot()
    scene = load_scene("pa10-paper")
    task = PA10_PAPER.task
    fast1 = make_evaluator(robot, task, scene, "fast", threads=1)
    fast_all = make_evaluator(robot, task, scene, "fast", threads=None)
    closed = make_evaluator(robot, task, scene, "fast", threads=1, closed_form=True)
    ref = make_evaluator(robot, task, scene, "reference")
    loop = plain_loop(robot, fast1.task, scene)
    Q = robot.random_configurations(max(sizes), np.random.default_rng(0))

    # the three must agree before they are timed
    sample = Q[:64]
    s_fast, s_ref, s_loop = fast1(sample), ref(sample), loop(sample)
    clear = ref.evaluate(sample).potential > -1000.0
    assert np.allclose(s_fast[clear], s_ref[clear], rtol=1e-9, atol=1e-9)
    assert np.allclose(s_loop[clear], s_ref[clear], rtol=1e-6, atol=1e-6)

    cores = int(numba.config.NUMBA_NUM_THREADS)
    rows, res = (
        [],
        {
            "fast_1thread_per_s": {},
            "reference_1thread_per_s": {},
            "fast_all_cores_per_s": {},
            "fast_closed_form_1thread_per_s": {},
        },
    )
    for n in sizes:
        Qn = Q[:n]
        t_fast = time_call(lambda Qn=Qn: fast1.evaluate(Qn), min_time=min_time)
        t_all = time_call(lambda Qn=Qn: fast_all.evaluate(Qn), min_time=min_time)
        t_closed = time_call(lambda Qn=Qn: closed.evaluate(Qn), min_time=min_time)
        t_ref = time_call(lambda Qn=Qn: ref.evaluate(Qn), warmup=1, min_time=min_time, min_reps=3)
        res["fast_1thread_per_s"][str(n)] = n / t_fast["median"]
        res["fast_all_cores_per_s"][str(n)] = n / t_all["median"]
        res["reference_1thread_per_s"][str(n)] = n / t_ref["median"]
        res["fast_closed_form_1thread_per_s"][str(n)] = n / t_closed["median"]
        for name, t in (
            ("fast 1 thread", t_fast),
            ("fast closed-form SVD", t_closed),
            (f"fast {cores} threads", t_all),
            ("reference", t_ref),
        ):
            rows.append(
                [
                    name,
                    str(n),
                    f"{n / t['median']:,.0f}",
                    f"{t['median'] * 1e3:.3f}",
                    f"{t['p95'] * 1e3:.3f}",
                ]
            )
    t_loop = time_call(lambda: loop(Q[:64]), warmup=1, min_time=min_time, min_reps=3)
    loop_per_s = 64 / t_loop["median"]
    rows.append(
        [
            "plain pin+coal loop",
            "64",
            f"{loop_per_s:,.0f}",
            f"{t_loop['median'] * 1e3:.3f}",
            f"{t_loop['p95'] * 1e3:.3f}",
        ]
    )
    print_table(
        f"AMSIP evaluator, PA10 paper scene ({len(scene.shapes)} boxes, "
        f"{len(fast1.shapes)} link capsules), numba {numba.__version__}, coal {coal.__version__}",
        ["backend", "N", "configs/s", "median ms", "p95 ms"],
        rows,
    )
    with tempfile.TemporaryDirectory() as cache:
        cold = first_call(cache)
        warm = first_call(cache)
    big = str(sizes[-1] if args.quick else 512)
    ratio = res["fast_1thread_per_s"][big] / loop_per_s
    print(f"fast (1 thread, N={big}) / plain loop: x{ratio:.1f}")
    print(
        f"first call in a fresh process: cold (compiling) {cold[1]:.2f} s, "
        f"warm (cache) {warm[1]:.3f} s; import + model + scene {warm[0]:.2f} s"
    )
    print()
    result = {
        "bench": "evaluator",
        "scene": "pa10-paper",
        "fast_1thread_per_s": res["fast_1thread_per_s"],
        "reference_1thread_per_s": res["reference_1thread_per_s"],
        "loop_1thread_per_s": loop_per_s,
        "fast_all_cores_per_s": res["fast_all_cores_per_s"],
        "fast_closed_form_1thread_per_s": res["fast_closed_form_1thread_per_s"],
        "fast_vs_loop_512": ratio,
        "cores": cores,
        "cold_first_call_s": cold[1],
        "warm_first_call_s": warm[1],
    }
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
