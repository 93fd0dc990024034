"""``python -m slosh.derive [--out DIR] MODES...``: regenerate ``generated/``."""

import argparse
import sys

from slosh.output import check_folder

from .generate import MARKER, generate, write


def _mode_count(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 or str(n) != text.strip():
        raise ValueError(f"make derive: MODES = {text!r}: each mode count must be an integer >= 1")
    return n


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m slosh.derive", description=__doc__)
    parser.add_argument("--out", default="generated",
                        help="output folder: new, empty, or one this generator wrote (replaced as a whole)")
    parser.add_argument("modes", nargs="+", help="slosh mode counts, e.g. 1 2 3")
    args = parser.parse_args(argv)
    try:
        modes = sorted({_mode_count(m) for m in args.modes})
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    try:
        check_folder(args.out, MARKER, "python -m slosh.derive", "--out")  # before the derivation's minutes
        write(generate(modes), args.out)
    except ValueError as exc:  # slosh.errors.InputError: a folder the generator may not replace
        print(exc, file=sys.stderr)
        return 2
    print(f"wrote {args.out}/ for modes {' '.join(map(str, modes))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
