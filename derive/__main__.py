"""``python -m slosh.derive [--out DIR] MODES... [--bending N:K ...]``: regenerate ``generated/``."""

import argparse
import sys

from slosh.output import check_folder

from .generate import MARKER, generate, write


def _count(text, field, low):
    try:
        n = int(text)
    except ValueError:
        n = low - 1
    if n < low or str(n) != text.strip():
        raise ValueError(f"make derive: {field} = {text!r}: each mode count must be an integer >= {low}")
    return n


def _pair(text):
    """``"2:1"``: a flexible model of 2 slosh modes and 1 bending mode."""
    slosh, sep, bending = text.partition(":")
    if not sep:
        raise ValueError(f"make derive: BENDING = {text!r}: each entry must be SLOSH:BENDING, e.g. 2:1")
    return _count(slosh, "BENDING", 1), _count(bending, "BENDING", 1)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m slosh.derive", description=__doc__)
    parser.add_argument("--out", default="generated",
                        help="output folder: new, empty, or one this generator wrote (replaced as a whole)")
    parser.add_argument("modes", nargs="+", help="slosh mode counts of the rigid models, e.g. 1 2 3")
    parser.add_argument("--bending", nargs="*", default=[], metavar="N:K",
                        help="flexible models, slosh modes N with K bending modes, e.g. 2:1 2:2")
    args = parser.parse_args(argv)
    try:
        modes = sorted({_count(m, "MODES", 1) for m in args.modes})
        bending = sorted({_pair(b) for b in args.bending})
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    try:
        check_folder(args.out, MARKER, "python -m slosh.derive", "--out")  # before the derivation's minutes
        write(generate(modes, bending), args.out)
    except ValueError as exc:  # slosh.errors.InputError: a folder the generator may not replace
        print(exc, file=sys.stderr)
        return 2
    flexible = f", flexible {' '.join(f'{n}:{k}' for n, k in bending)}" if bending else ""
    print(f"wrote {args.out}/ for modes {' '.join(map(str, modes))}{flexible}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
