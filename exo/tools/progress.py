"""Progress on stderr for every long step (simulating, rendering, a sweep's runs, a study's
trials): what it does, how far, how long is left; silent when stderr is not a terminal."""

import sys


class _Silent:
    """A bar that prints nothing, for stderr that is not a terminal (tqdm, 0.15 s to import,
    stays unimported: a short run's start-up)."""

    def __init__(self, done):
        self.n = done

    def update(self, count=1):
        self.n += count

    def set_postfix_str(self, text, refresh=True):
        """Nothing to show."""

    def set_description_str(self, text, refresh=True):
        """Nothing to show."""

    def close(self):
        """Nothing to close."""

    def __enter__(self):
        return self

    def __exit__(self, *_):
        return False


def bar(total, done=0, unit="run", description=None, bar_format=None, leave=True):
    """A tqdm bar of ``total`` items, ``done`` of them finished; silent (it prints nothing)
    when stderr is not a terminal; ``leave``: its last state stays on the terminal."""
    if not sys.stderr.isatty():
        return _Silent(done)
    from tqdm import tqdm

    return tqdm(
        total=total, initial=done, unit=unit, desc=description, bar_format=bar_format,
        file=sys.stderr, dynamic_ncols=True, disable=None, leave=leave,
    )  # fmt: skip


class Simulating:
    """A bar in simulated seconds for :func:`exo.sim.simulation.simulate`'s ``progress``
    callback (steps done); it says "compiling" until the first steps are done, since the
    first run after an update compiles the native loop (tens of seconds)."""

    def __init__(self, scenario):
        self.timestep = scenario.timestep
        self.bar = bar(
            round(scenario.duration, 6), unit="s", description="compiling or loading the loop",
            bar_format="{desc}: {n:.2f} of {total:.2f} s simulated [{elapsed}<{remaining}]",
            leave=False,
        )  # fmt: skip

    def __call__(self, steps):
        if self.bar.n == 0:
            self.bar.set_description_str("simulating", refresh=False)
        self.bar.update(steps * self.timestep)

    def close(self):
        self.bar.close()


def frames(iterable, total, description="rendering"):
    """``iterable`` of video frames with a bar of ``total`` frames."""
    with bar(total, unit="frame", description=description, leave=False) as frame_bar:
        for frame in iterable:
            yield frame
            frame_bar.update()
