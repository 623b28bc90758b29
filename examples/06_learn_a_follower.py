"""Learn a follower: CMA-ES optimises the optimised follower's six options on the engine.

The follower (``hotcold.policies.optimised``) is Hot-Cold's window comparison with a graded
response: the heading turns by a blend of a "cold" and a "hot" angle, weighted by how much
the window mean fell or rose, with a learned window size and halt margin. Training starts
from Hot-Cold's paper values in that form and scores every candidate on the engine itself,
all candidates on the same seeds (common random numbers: the same target paths and fading),
over σ 0, 2, 4, 6 dB and robot speeds 7.2 and 14.4 km/h (``hotcold.experiments.learn``).
Then it compares the result with Hot-Cold on held-out seeds, in those conditions and in
four that training never saw, with paired 95 % intervals, and saves the parameters.

Run it (about 3 minutes on a loaded 2-core machine: 1-2 min of training, then the held-out
evaluation)::

    python examples/06_learn_a_follower.py                     # writes out/optimised.json
    python examples/06_learn_a_follower.py --out src/hotcold/policies/data/optimised.json

The second form writes the file the package ships (the follower's defaults); the shipped
file was made by exactly that command, with the defaults below. Options: ``--generations``,
``--popsize``, ``--seeds`` (training seeds 1..N), ``--cycles``, ``--cma-seed``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hotcold.experiments.learn import TRAIN_CONDITIONS, Training, held_out_comparison, train


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--popsize", type=int, default=16)
    ap.add_argument("--seeds", type=int, default=40, help="training seeds 1..N")
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--cma-seed", type=int, default=1, help="CMA-ES's own sampling seed")
    ap.add_argument("--held-out-seeds", type=int, default=100, help="from 100001")
    ap.add_argument("--out", type=Path, default=Path("out/optimised.json"))
    args = ap.parse_args(argv)
    for name in ("generations", "popsize", "seeds", "cycles", "held_out_seeds"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')}: must be >= 1")
    training = Training(seeds=range(1, args.seeds + 1), cycles=args.cycles)

    def progress(g: int, best: float, mean: float) -> None:
        print(f"  generation {g:3d}: best {best:7.3f} m, population mean {mean:7.3f} m", flush=True)

    print(
        f"training on seeds 1..{args.seeds}, {len(TRAIN_CONDITIONS)} conditions, "
        f"{args.cycles} cycles, CMA-ES {args.generations} x {args.popsize}"
    )
    result = train(
        training,
        generations=args.generations,
        popsize=args.popsize,
        seed=args.cma_seed,
        progress=progress,
    )
    print(
        f"start (Hot-Cold's values) {result.start_fitness:.3f} m -> best {result.fitness:.3f} m"
        f" in {result.seconds:.0f} s"
    )
    print("learned options:", json.dumps(result.options))
    seeds = range(100_001, 100_001 + args.held_out_seeds)
    rows = held_out_comparison(result.options, seeds=seeds, cycles=args.cycles)
    print(f"held-out seeds {seeds.start}..{seeds.stop - 1}: optimised - Hot-Cold (SWS 4, 137°)")
    for row in rows:
        print(
            f"  {row['condition']:58s} {row['optimised_m']:7.2f} m vs {row['hotcold_m']:7.2f} m"
            f"  diff {row['minus_hotcold_m']:+6.2f} ± {row['minus_hotcold_ci95_m']:.2f} m"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "follower": "optimised",
        "options": result.options,
        "made_by": "python examples/06_learn_a_follower.py "
        + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()),
        "training": {
            "preset": training.preset,
            "conditions": list(TRAIN_CONDITIONS),
            "seeds": [training.seeds.start, training.seeds.stop - 1],
            "cycles": args.cycles,
            "fitness_m": result.fitness,
            "start_fitness_m": result.start_fitness,
            "history": result.history,
        },
        "held_out": rows,
    }
    args.out.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
