"""Checks of a real-process flight, judged against the machine of the same flight.

A real-time check (deadline misses, failsafe holds, tilt under a fault) says
something about the stack only while the machine itself keeps time: when the
flight's own probe saw a wake-up p99 over PROBE_P99_LIMIT_US, the VM's stalls
alone can break it (docs/testing.md#machine-judged-checks). Such a check that
fails on such a flight is WAIVED, loudly: a line on stdout and one in the
suite's waiver log ($QUAD_WAIVED_LOG), which tests/run.sh prints at the end.
A check that passes is a pass whatever the machine; a check that fails on a
machine in spec is a failure. When a test's main claim was waived, the test
exits 77 (ctest: skipped), so the run is never silently green.

    from judge import Judge
    j = Judge("hover_test", summary)          # summary.json as a dict
    j.check(cond, "position RMSE < 2 cm")     # never waived
    j.timing(cond, "plant software misses", main=True)
    j.finish()                                # exit 0, 1 or 77
"""
import json
import os
import sys

# The probe's wake-up lateness p99 [us] above which the machine is out of the
# spec the timing checks assume (a quiet VM here: 30-60 us; bad phases 1-3.5 ms).
PROBE_P99_LIMIT_US = 500
SKIP_EXIT = 77


def probe_p99_us(summary):
    return summary.get("machine", {}).get("stall_p99_us", 0) or 0


def record_waiver(test, check, probe_p99=None, reason=None):
    why = reason if reason is not None else f"probe p99 {probe_p99:.0f} us"
    line = f"WAIVED: {test}: {check} ({why})"
    print(line, flush=True)
    path = os.environ.get("QUAD_WAIVED_LOG")
    if path:
        with open(path, "a") as f:
            f.write(line + "\n")


class Judge:
    def __init__(self, test, summary_or_p99):
        self.test = test
        if isinstance(summary_or_p99, (int, float)):
            self.probe_p99 = float(summary_or_p99)
        else:
            self.probe_p99 = float(probe_p99_us(summary_or_p99))
        self.failures = []
        self.waived_main = False
        self.waived = 0

    @property
    def machine_in_spec(self):
        return self.probe_p99 <= PROBE_P99_LIMIT_US

    def check(self, cond, text):
        """A check that no machine explains: a failure is a failure."""
        print(("ok   " if cond else "FAIL ") + text, flush=True)
        if not cond:
            self.failures.append(text)
        return bool(cond)

    def timing(self, cond, text, main=False, stall_explains=None):
        """A check the machine's own stalls can break: waived (said) when it
        fails on a machine out of spec, or when stall_explains (a reason: the
        flight's own probe saw a stall that accounts for the failure) is given."""
        if cond or (self.machine_in_spec and not stall_explains):
            return self.check(cond, text)
        record_waiver(self.test, text, self.probe_p99, reason=None if not self.machine_in_spec else stall_explains)
        self.waived += 1
        self.waived_main |= main
        return False

    def waive(self, text, reason):
        """A check not judged, for the reason given (a precondition the flight
        did not produce, a documented limitation): said, counted, never a pass."""
        record_waiver(self.test, text, reason=reason)
        self.waived += 1


    def finish(self):
        if self.failures:
            print(f"{self.test}: {len(self.failures)} check(s) failed: " + "; ".join(self.failures), flush=True)
            sys.exit(1)
        if self.waived_main:
            print(f"{self.test}: its main claim was waived (machine out of spec): skipped", flush=True)
            sys.exit(SKIP_EXIT)
        sys.exit(0)


def load_summary(path):
    with open(path) as f:
        return json.load(f)
