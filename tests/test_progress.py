"""The one progress display: plain rate-limited lines in a log, one updating line on a TTY."""

import io

from uavuq_bayes import progress


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_log_gets_a_line_per_phase_and_at_most_one_per_interval_within_it():
    stream, clock = io.StringIO(), Clock()
    report = progress.Reporter(stream, tty=False, clock=clock)
    report("compiling", 0, 0)
    for k in range(1, 101):
        clock.now = 0.5 * k
        report("sampling", k, 100)
    report.finish()
    lines = stream.getvalue().splitlines()
    assert lines[0] == "uavuq: compiling"
    assert lines[1].startswith("uavuq: sampling 1/100 (1 %)")
    assert lines[-1].startswith("uavuq: sampling 100/100 (100 %)")
    # 50 s of sampling at one update per 0.5 s: a line every LOG_INTERVAL = 10 s, plus the end.
    assert len(lines) == 2 + 50 / progress.LOG_INTERVAL
    assert "\r" not in stream.getvalue() and "\x1b" not in stream.getvalue()


def test_a_terminal_gets_one_line_redrawn_in_place_and_ended_by_finish():
    stream, clock = Terminal(), Clock()
    report = progress.reporter(stream)
    assert report.tty
    report.clock = clock
    report("warm-up", 0, 10)
    clock.now = 1.0
    report("warm-up", 10, 10)
    report("sampling", 3, 10)
    report.finish()
    text = stream.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")
    assert text.count("\r") == 3
    last = text.rstrip("\n").split("\r")[-1]
    assert last.startswith("uavuq: sampling 3/10 (30 %)")
