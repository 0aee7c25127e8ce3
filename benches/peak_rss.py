#!/usr/bin/env python3
"""Peak resident memory of `rotorvib` on hostile inputs (docs/outputs.md, "Safety figures").

Each case is an input that once made the program allocate what the input merely claimed, read a
device without end, or fail late: a 60-byte Matrix Market header declaring 16384 x 16384, a
MAT-file whose compressed element declares 3 GiB, a link to /dev/zero named as a matrix, an OP4
value format whose width overflows, a sweep of 1 000 000 points, `frf` of 10⁹ frequencies,
--threads 1000000, a 300-byte
load-case name, a stiffness of 1.7976931348623157e308. Every case must fail (exit status 1) with
one message; the script prints, per case and command, the exit status, the wall time and the peak
resident set size of the process (GNU time), and the largest of them.

    python3 benches/peak_rss.py [path/to/rotorvib]

The default binary is target/release/rotorvib (build it with `cargo build --release`).
"""

import os
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "scenarios"
CORPUS = REPO / "tests" / "data" / "malformed"


def example(edit):
    """The example scenario, data paths absolute, edited by `edit`."""
    text = (SCEN / "example-plant.toml").read_text()
    text = text.replace('"data/example-plant/', f'"{SCEN / "data/example-plant"}/')
    return edit(text)


def mat_declaring(n):
    """A Level 5 MAT-file of one compressed element whose inflated tag declares n bytes."""
    tag = struct.pack("<II", 14, n)
    z = zlib.compress(tag)
    head = b"MATLAB 5.0".ljust(116, b" ") + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"
    return head + struct.pack("<II", 15, len(z)) + z


def cases(d: Path):
    """(name, scenario path or None, extra arguments) per case, files written into d."""
    out = []

    def scenario(name, text, files=()):
        folder = d / name
        folder.mkdir()
        for fname, content in files:
            p = folder / fname
            if isinstance(content, bytes):
                p.write_bytes(content)
            else:
                p.write_text(content)
        sc = folder / "scenario.toml"
        sc.write_text(text)
        return sc

    a = str(SCEN / "data/example-plant/A.mtx")
    big = "%%MatrixMarket matrix coordinate real general\n16384 16384 0\n"
    out.append(("mtx header 16384x16384", scenario(
        "mtx", example(lambda t: t.replace(f'"{a}"', '"A.mtx"')), [("A.mtx", big)]), []))
    folder = d / "zero"
    folder.mkdir()
    os.symlink("/dev/zero", folder / "A.mtx")
    sc = folder / "scenario.toml"
    sc.write_text(example(lambda t: t.replace(f'"{a}"', '"A.mtx"')))
    out.append(("/dev/zero as a matrix", sc, []))
    mat_text = (CORPUS / "mat-truncated/scenario.toml").read_text()
    out.append(("mat declaring 3 GiB", scenario(
        "mat", mat_text, [("plant.mat", mat_declaring(0xC0000000))]), []))
    op4 = (CORPUS / "op4-ascii-nan/plant.op4").read_text().replace(
        "1P,3E23.16", "1P,2E9223372036854775808", 1)
    op4_text = (CORPUS / "op4-ascii-nan/scenario.toml").read_text().replace(
        '"../plant/', f'"{CORPUS / "plant"}/')
    out.append(("op4 format overflow", scenario("op4", op4_text, [("plant.op4", op4)]), []))
    out.append(("sweep of 1e6 points", scenario("points", example(
        lambda t: t.replace("points = 400", "points = 1000000"))), []))
    out.append(("300-byte load case name", scenario("name", example(
        lambda t: t.replace('name = "vertical-hub"', 'name = "' + "v" * 300 + '"'))), []))
    out.append(("stiffness 1.797e308", scenario("stiff", example(
        lambda t: t.replace("61590.0", "1.7976931348623157e308"))), []))
    out.append(("--threads 1000000", SCEN / "example-plant.toml", ["--threads", "1000000"]))
    return out


TIME = Path("/usr/bin/time")


def measure(args, cwd):
    """(status, seconds, peak RSS in MiB, stderr) of one run. The peak is measured by GNU time,
    whose small process forks the program: Linux keeps a process's peak RSS across exec, so a
    child forked from this Python process would report at least Python's own size."""
    t = time.monotonic()
    with tempfile.NamedTemporaryFile("r") as rss:
        p = subprocess.run([str(TIME), "-o", rss.name, "-f", "%M", *args], cwd=cwd,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        kib = float(rss.read().strip().splitlines()[-1])
    err = p.stderr.decode(errors="replace")
    return p.returncode, time.monotonic() - t, kib / 1024.0, err


def main():
    binary = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "target/release/rotorvib"
    if not TIME.exists():
        sys.exit("GNU time (/usr/bin/time) is needed to measure the peak RSS of the program")
    worst = 0.0
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "inputs"
        d.mkdir()
        work = Path(tmp) / "work"
        work.mkdir()
        print(f"{'case':<26} {'command':<6} {'status':>6} {'seconds':>8} {'peak RSS MiB':>13}")
        for name, sc, extra in cases(d):
            for cmd in ["check", "run"]:
                if extra and cmd == "check":
                    continue
                code, secs, mib, err = measure([str(binary), cmd, str(sc), *extra], work)
                worst = max(worst, mib)
                ok = code == 1 and err.count("error:") == 1 and not any(work.iterdir())
                failures += not ok
                print(f"{name:<26} {cmd:<6} {code:>6} {secs:>8.2f} {mib:>13.1f}"
                      + ("" if ok else "  UNEXPECTED: " + err.strip()[:200]))
        # frf asked for 10^9 frequencies (8 GB of ω alone, 200 GB of response).
        m = SCEN / "data/example-plant"
        frf = [str(binary), "frf", "--a", str(m / "A.mtx"), "--b", str(m / "B.mtx"), "--c",
               str(m / "C.mtx"), "--freq-hz", "1,10,1000000000", "--out", str(work / "g.csv")]
        code, secs, mib, err = measure(frf, work)
        worst = max(worst, mib)
        ok = code == 1 and err.count("error:") == 1 and not any(work.iterdir())
        failures += not ok
        print(f"{'frf of 1e9 frequencies':<26} {'frf':<6} {code:>6} {secs:>8.2f} {mib:>13.1f}"
              + ("" if ok else "  UNEXPECTED: " + err.strip()[:200]))
        # For scale: a valid run of the example scenario (it exits 0 and writes its results).
        out = Path(tmp) / "example-results"
        code, secs, mib, _ = measure(
            [str(binary), "run", str(SCEN / "example-plant.toml"), "--out", str(out)], work)
        print(f"{'(valid example run)':<26} {'run':<6} {code:>6} {secs:>8.2f} {mib:>13.1f}")
        failures += code != 0
    print(f"largest peak RSS of a hostile case: {worst:.1f} MiB")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
