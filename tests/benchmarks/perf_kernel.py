"""Where the compiled kernels spend their time, instruction by instruction: a sampling profile.

The KVM guest has no hardware performance counters (``perf stat`` reports cycles and
instructions "not supported"), but the kernel's software clock still samples: ``perf record -e
cpu-clock`` interrupts the process at a fixed rate and records the instruction pointer. Numba's
machine code lives in anonymous memory with no symbols, so the profiled process keeps the ELF
object of every library it loads from numba's cache (one per entry point, its callees linked
in) and the address of each; afterwards this script maps the samples to the objects' functions
(``nm``) and, for the functions asked for, to the instructions of ``objdump -d``::

    .venv/bin/python tests/benchmarks/perf_kernel.py [--mode single|block] [--dt 0.001]
        [--calls 6] [--top 40] [--annotate derivatives,control] [--listing DIR]

``single`` flies the long survey (``simulate``), ``block`` one 16-lane ``fly_block`` call of
30 s of flight (``ab_inproc.block_args``). It prints one JSON object: the share of the samples
per function (of the samples in the loaded libraries) and, per annotated function, the hottest
instructions with their share (``--listing``: every instruction, to a file per function). A
timer interrupt is taken at an instruction boundary, so a sample lands on the instruction that
was waiting to retire: long-latency instructions, and those that wait for one, collect the
samples (a profile of where the time is spent, not of why). The kernels must be in numba's cache
(run the script twice after a change). Needs ``perf`` and binutils; a
``kernel.perf_event_paranoid`` of 2 or less is enough for a process of one's own.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: perf's sampling rate (Hz) of the software clock.
FREQUENCY = 4999


def _child(mode: str, dt_s: float, calls: int, workdir: Path) -> None:
    """Fly the kernel ``calls`` times, then write the loaded objects and their addresses."""
    from engine.api import SimOptions, simulate
    from engine.presets import M690A
    from engine.reference import LONG_SURVEY

    kept = _keep_objects()
    options = SimOptions(dt_s=dt_s)
    if mode == "single":
        def call() -> None:
            simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, options)
    else:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from ab_inproc import block_args  # a sibling script

        fly_block, block, _ = block_args("engine", dt_s, 30.0)

        def call() -> None:
            fly_block(*block)

    call()  # compile or load
    t0 = time.process_time()
    for _ in range(calls):
        call()
    cpu = time.process_time() - t0
    # Each library numba loaded is one ELF object; its exported functions have an address to ask
    # for, and its local ones (callees inlined or linked in) lie at their offset from the same
    # .text section's start.
    table = {}
    for n, (library, obj) in enumerate(kept.values()):
        path = workdir / f"lib{n}.o"
        path.write_bytes(obj)
        symbols = _symbols(path)
        # A weak symbol's address may be another library's copy: the base from a strong one.
        strong = [name for name, (_, _, kind) in symbols.items() if kind == "T"]
        if not strong:
            continue
        text = library.get_pointer_to_function(strong[0]) - symbols[strong[0]][0]
        for name, (value, size, _) in symbols.items():
            table[f"{path.name}:{name}"] = [text + value, value, size]
    (workdir / "symbols.json").write_text(json.dumps({"cpu_s": cpu, "calls": calls,
                                                      "table": table}))  # fmt: skip


def _keep_objects() -> dict[str, tuple[Any, bytes]]:
    """The object code of every library numba loads from its cache, by name (numba hands it to
    LLVM's JIT and drops it)."""
    from numba.core.codegen import CPUCodeLibrary

    kept: dict[str, tuple[Any, bytes]] = {}
    set_object = CPUCodeLibrary._set_compiled_object

    def keep(self: Any, value: bytes) -> None:
        kept[self.name] = (self, value)
        set_object(self, value)

    CPUCodeLibrary._set_compiled_object = keep  # type: ignore[method-assign]
    return kept


def _symbols(obj: Path) -> dict[str, tuple[int, int, str]]:
    """Function symbols of an object file: name -> (offset in .text, size, nm's type: t, T or W
    (weak: the callees linked in))."""
    out = subprocess.run(["nm", "-S", "--defined-only", str(obj)], check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    found = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTW":
            found[parts[3]] = (int(parts[0], 16), int(parts[1], 16), parts[2])
    return found


def _short(name: str) -> str:
    """``engine.core.dynamics.derivatives[W=1]`` from a mangled numba name."""
    m = re.match(r"_ZN((?:\d+\w+?)+)B\d", name)
    if not m:
        return name[:60]
    parts, rest = [], m.group(1)
    while rest:
        n = re.match(r"(\d+)", rest)
        if not n:
            break
        k = int(n.group(1))
        parts.append(rest[len(n.group(1)) : len(n.group(1)) + k])
        rest = rest[len(n.group(1)) + k :]
    lanes = re.search(r"Literal_5bint_5d_28(\d+)_29", name)
    return ".".join(parts) + (f"[W={lanes.group(1)}]" if lanes else "")


def _disassemble(obj: Path, name: str) -> dict[int, str]:
    """Offset (in the section) -> instruction text of function ``name``."""
    out = subprocess.run(["objdump", "-d", "--no-show-raw-insn", f"--disassemble={name}",
                          str(obj)], check=True, capture_output=True, text=True).stdout  # fmt: skip
    found = {}
    for line in out.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(.*)", line)
        if m:
            found[int(m.group(1), 16)] = re.sub(r"\s+", " ", m.group(2)).strip()
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mode", choices=("single", "block"), default="single")
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--calls", type=int, default=6)
    parser.add_argument("--top", type=int, default=40, help="instructions listed per function")
    parser.add_argument("--annotate", default="derivatives",
                        help="comma-separated function names to list by instruction")  # fmt: skip
    parser.add_argument("--listing", help="folder to write each annotated function's whole "
                        "listing to, every instruction with its samples")  # fmt: skip
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.mode, args.dt, args.calls, Path(args.child))
        return
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        data = work / "perf.data"
        cmd = [sys.executable, __file__, "--mode", args.mode, "--dt", str(args.dt),
               "--calls", str(args.calls), "--child", str(work)]  # fmt: skip
        subprocess.run(["perf", "record", "-q", "-e", "cpu-clock", "-F", str(FREQUENCY),
                        "-o", str(data), "--", *cmd], check=True)  # fmt: skip
        info = json.loads((work / "symbols.json").read_text())
        ips = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip"], check=True,
                             capture_output=True, text=True).stdout.split()  # fmt: skip
        table = sorted((addr, key, value, size) for key, (addr, value, size)
                       in info["table"].items())  # fmt: skip
        by_fn: collections.Counter[str] = collections.Counter()
        by_ins: dict[str, collections.Counter[int]] = collections.defaultdict(collections.Counter)
        total = 0
        for text in ips:
            ip = int(text, 16)
            total += 1
            for addr, name, value, size in table:
                if addr <= ip < addr + size:
                    by_fn[name] += 1
                    by_ins[name][ip - addr + value] += 1
                    break
        in_kernel = sum(by_fn.values())
        report: dict[str, Any] = {
            "mode": args.mode, "dt_s": args.dt, "calls": args.calls,
            "cpu_s_per_call": info["cpu_s"] / args.calls, "samples": total,
            "samples_in_libraries": in_kernel,
            "functions": {f"{_short(key.split(':', 1)[1])} ({key.split(':')[0]})":
                          round(100.0 * k / in_kernel, 2) for key, k in by_fn.most_common()},
            "load_average": os.getloadavg()[0],
        }  # fmt: skip
        wanted = [w for w in args.annotate.split(",") if w]
        for key, counts in by_ins.items():
            obj, name = key.split(":", 1)
            short = _short(name)
            if not any(short.split("[")[0].endswith("." + w) for w in wanted):
                continue
            listing = _disassemble(work / obj, name)
            n_fn = sum(counts.values())
            if args.listing:
                Path(args.listing).mkdir(parents=True, exist_ok=True)
                rows = [f"{100.0 * counts[off] / n_fn:5.2f} {off:6x} {ins}\n"
                        for off, ins in sorted(listing.items())]  # fmt: skip
                Path(args.listing, short.replace("/", "_") + ".txt").write_text("".join(rows))
            report[f"{short} ({obj})"] = {
                "instructions": len(listing), "samples": n_fn,
                "top": [f"{100.0 * k / n_fn:5.2f}% {off:6x} {listing.get(off, '?')}"
                        for off, k in counts.most_common(args.top)],
            }  # fmt: skip
        print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
