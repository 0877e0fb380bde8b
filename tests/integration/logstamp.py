"""The components' log stamps, "[HH:MM:SS.fff]" in local time of day, as moments.

A stamp carries no date: a moment is taken as the latest one at or before
now with that time of day, so a flight across midnight still counts from
its own start.
"""
import datetime
import re

_STAMP = re.compile(r"\[(\d+):(\d+):(\d+(?:\.\d+)?)\]")
DAY_S = 86400.0


def time_of_day_s(line):
    """The stamp's seconds since local midnight."""
    h, m, s = _STAMP.match(line).groups()
    return int(h) * 3600 + int(m) * 60 + float(s)


def now_time_of_day_s(now=None):
    n = now or datetime.datetime.now()
    return n.hour * 3600 + n.minute * 60 + n.second + n.microsecond * 1e-6


def epoch_s(line):
    """The stamp's moment in epoch seconds (time.time()'s clock)."""
    n = datetime.datetime.now()
    return n.timestamp() - (now_time_of_day_s(n) - time_of_day_s(line)) % DAY_S
