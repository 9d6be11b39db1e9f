"""The review tests' checks: each prints ok/FAIL with what it checked; failures collects the failed."""

failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what, flush=True)
    if not condition:
        failures.append(what)
    return condition


def finish(work, note=""):
    """The exit status: 1 with the failures counted (the work folder kept to look at), else 0 and
    the work folder removed."""
    import shutil
    if failures:
        print(f"{len(failures)} checks failed; work folder: {work}{note}")
        return 1
    shutil.rmtree(work, ignore_errors=True)
    return 0
