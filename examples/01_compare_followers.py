"""Example 1: Hot-Cold against trilateration on the same 50 seeds, with a paired interval.

Every run of a seed shares that seed's target path and fading, whatever the follower, so the
difference of two followers is best judged on the per-seed differences (a paired interval).

Run: .venv/bin/python examples/01_compare_followers.py
"""

from scipy import stats

from hotcold.sim import SimConfig, simulate


def main() -> None:
    # the published simulator's model, shadowing sigma = 2 dB; Hot-Cold with a window of 5 samples
    hotcold = SimConfig.reference(radio={"sigma_db": 2.0}, policy={"sws": 5})
    trilateration = hotcold.with_(policy={"name": "trilateration"})

    runs = simulate([hotcold, trilateration], seeds=range(1, 51)).runs
    by_seed = runs.pivot(index="seed", columns="config", values="avg_distance_m")
    diff = by_seed[0] - by_seed[1]  # Hot-Cold minus trilateration, per seed [m]
    lo, hi = stats.t.interval(0.95, len(diff) - 1, loc=diff.mean(), scale=stats.sem(diff))

    print(f"average robot-target distance over {len(by_seed)} seeds, 2000 cycles of 0.5 s:")
    print(f"  Hot-Cold (SWS 5)  {by_seed[0].mean():6.2f} m")
    print(f"  trilateration     {by_seed[1].mean():6.2f} m")
    print(f"  difference        {diff.mean():+6.2f} m, 95 % paired interval [{lo:+.2f}, {hi:+.2f}]")


if __name__ == "__main__":
    main()
