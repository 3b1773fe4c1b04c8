"""Progress of a long run on one terminal line: items done, rate, time left.

Shown only when the stream is a terminal and not quieted, so pipes, logs and CI get
nothing but the final summary their command prints itself."""
import sys
import time

#: redraw at most this often (seconds): a fast turntable would otherwise spend its time
#: writing to the terminal
REDRAW_S = 0.1


class Progress:
    def __init__(self, total, label="frames", unit="fps", stream=None, quiet=False):
        self.total = int(total)
        self.label, self.unit = label, unit
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = not quiet and bool(isatty and isatty())
        self.done = 0
        self.failed = 0
        self.start = time.perf_counter()
        self._drawn = 0.0
        self._width = 0

    @property
    def elapsed(self):
        return time.perf_counter() - self.start

    def update(self, n=1, failed=0):
        self.done += n
        self.failed += failed
        now = time.perf_counter()
        if self.enabled and (now - self._drawn >= REDRAW_S or self.done >= self.total):
            self._drawn = now
            self._draw(self.line())

    def line(self):
        elapsed = self.elapsed
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        text = f"{self.label} {self.done}/{self.total}"
        if self.failed:
            text += f" ({self.failed} failed)"
        text += f"  {rate:.1f} {self.unit}"
        if self.done < self.total:
            text += "  " + (f"{_clock(left)} left" if left != float("inf") else "-- left")
        return text

    def _draw(self, text):
        pad = max(self._width - len(text), 0)
        self._width = len(text)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()

    def close(self):
        """End the progress line (the caller prints its summary after it)."""
        if self.enabled and self._width:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds):
    seconds = int(seconds + 0.5)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
