"""Trials per second of ``exo tune`` on a Dask LocalCluster of 1 and of N workers.

Starts a loopback LocalCluster (one process and one thread per worker), runs the same study
(hip-gait as it is, six conditions a trial) on it with each worker count, and prints trials
per second and their ratio.

Usage: python scripts/dask_scaling.py [--workers N] [--trials T]
"""

import argparse
import tempfile

from distributed import LocalCluster

from exo.tools import tune

CONDITIONS = ("sensor.delay=0.2,0.8,1.5", "plant.leg_mass_scale=0.8,1.2")


def study(trials, out, address):
    """The study of this measurement: hip-gait, CONDITIONS a trial, on the scheduler at
    ``address``."""
    return tune.Study("hip-gait", trials, out, conditions=CONDITIONS, holdout=(), dask=address,
                      progress=False)  # fmt: skip


def trials_per_second(workers, trials):
    with LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, tempfile.TemporaryDirectory() as folder:  # fmt: skip
        # one warm-up trial loads the compiled loop on every worker
        tune.run(study(1, f"{folder}/warm", cluster.scheduler_address))
        summary = tune.run(study(trials, f"{folder}/study", cluster.scheduler_address))
        return summary["trials_per_second"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--trials", type=int, default=12)
    args = parser.parse_args()
    one = trials_per_second(1, args.trials)
    many = trials_per_second(args.workers, args.trials)
    print(f"1 Dask worker:  {one:.3f} trials/s")
    print(f"{args.workers} Dask workers: {many:.3f} trials/s   ({many / one:.2f}x)")


if __name__ == "__main__":
    main()
