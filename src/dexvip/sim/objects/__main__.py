"""Command line: ``python -m dexvip.sim.objects generate [--out DIR] [NAME ...]`` and ``... show SPEC ...``."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from dexvip.sim.objects import library
from dexvip.sim.objects.asset import ObjectAsset, ObjectError
from dexvip.sim.objects.folder import write_folder
from dexvip.sim.objects.loader import library_dir, load_object


def _row(asset: ObjectAsset) -> str:
    x, y, z = asset.size * 100.0
    return f"{asset.name:<14}{len(asset.pieces):>7}   {x:5.1f} x {y:5.1f} x {z:5.1f}   {asset.affordance_region}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dexvip.sim.objects", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    generate = commands.add_parser("generate", help="write library objects as ContactDB-format folders")
    generate.add_argument("names", nargs="*", help="library objects to write (default: all 27)")
    generate.add_argument("--out", type=Path, default=None, help="output folder (default: <assets>/objects)")
    show = commands.add_parser("show", help="load objects and print pieces, size and affordance region")
    show.add_argument("specs", nargs="+", help="library names, object folders or mesh files")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")

    header = f"{'object':<14}{'pieces':>7}   {'size x y z (cm)':<21}   affordance region"
    try:
        if args.command == "generate":
            out = args.out if args.out is not None else library_dir()
            names = args.names or library.LIBRARY
            print(header)
            for name in names:
                asset = library.build(name)
                write_folder(asset, out / name)
                print(_row(asset))
            print(f"wrote {len(names)} objects to {out}")
        else:
            print(header)
            for spec in args.specs:
                print(_row(load_object(spec)))
    except ObjectError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
