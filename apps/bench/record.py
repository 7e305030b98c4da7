#!/usr/bin/python3
"""Runs one benchmark and stores its JSON report with the facts that make it a measurement.

usage: record.py NAME [--result-file FILE] -- COMMAND [ARGS...]

The report is COMMAND's JSON: the file FILE if given (for benchmarks that write one),
else the last line of its stdout that parses as JSON. It is stored in
docs/benchmarks/NAME.json with the command, the UTC date, the git commit, the machine
(CPU model, cores, memory, OS, compiler), the load average before and after the run, the
command's wall time and the peak resident set size of its largest process (under mpirun:
of the largest rank, as the kernel reports it to the waiting parent); docs/benchmarks.md is
rendered from these files by benchmarks_md.py.
"""
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def memory_gib():
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    return round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return None


def os_name():
    try:
        with open("/etc/os-release") as f:
            for line in f:
                if line.startswith("PRETTY_NAME="):
                    return line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return platform.platform()


def output_of(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT).stdout.strip()
    except OSError:
        return ""


def main(argv):
    if "--" not in argv or argv.index("--") < 1:
        sys.exit("usage: record.py NAME [--result-file FILE] -- COMMAND [ARGS...]")
    head, command = argv[:argv.index("--")], argv[argv.index("--") + 1:]
    name, result_file = head[0], None
    if len(head) == 3 and head[1] == "--result-file":
        result_file = head[2]
    elif len(head) != 1:
        sys.exit("usage: record.py NAME [--result-file FILE] -- COMMAND [ARGS...]")
    if not command or not name.replace("-", "").replace("_", "").isalnum():
        sys.exit("record.py: NAME must be letters, digits, '-' or '_', and a command must follow '--'")
    load_before = os.getloadavg()
    started = datetime.datetime.now(datetime.timezone.utc)
    clock = time.monotonic()
    # wait4 reports the child's resources including its waited-for descendants: for mpirun the
    # maximum resident set is the largest rank's.
    child = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    stdout = child.stdout.read()
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    wall_seconds = time.monotonic() - clock
    load_after = os.getloadavg()
    if child.returncode != 0:
        sys.exit(f"record.py: {' '.join(command)} exited {child.returncode}")
    if result_file:
        with open(result_file) as f:
            result = json.load(f)
    else:
        result = None
        for line in reversed(stdout.splitlines()):
            try:
                result = json.loads(line)
                break
            except ValueError:
                continue
        if result is None:
            sys.exit("record.py: the command printed no JSON line (does it take --json?)")
    record = {
        "name": name,
        "command": " ".join(os.path.basename(c) if i == 0 else c for i, c in enumerate(command)),
        "date": started.strftime("%Y-%m-%d %H:%M UTC"),
        "commit": output_of(["git", "rev-parse", "--short", "HEAD"]),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(), "memory_gib": memory_gib(), "os": os_name(),
                    "compiler": output_of(["c++", "--version"]).splitlines()[0] if output_of(["c++", "--version"]) else ""},
        "load_average_before": [round(x, 2) for x in load_before],
        "load_average_after": [round(x, 2) for x in load_after],
        "wall_seconds": round(wall_seconds, 3),
        "peak_rss_gb": round(usage.ru_maxrss / 2**20, 4),  # GiB: ru_maxrss is in KiB on Linux
        "result": result,
    }
    out_dir = os.path.join(ROOT, "docs", "benchmarks")
    os.makedirs(out_dir, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix="." + name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(record, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, os.path.join(out_dir, name + ".json"))
    print(f"recorded docs/benchmarks/{name}.json")


if __name__ == "__main__":
    main(sys.argv[1:])
