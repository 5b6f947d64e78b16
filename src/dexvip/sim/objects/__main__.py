"""Command line for the object library.

    python -m dexvip.sim.objects generate [--out DIR] [NAME ...]     build the generated objects into assets/
    python -m dexvip.sim.objects import-contactdb SRC ... [--out DIR]  convert ContactDB folders into assets/
    python -m dexvip.sim.objects show SPEC ...                         load objects, print their pieces and size
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from dexvip.sim.objects import library
from dexvip.sim.objects.asset import ObjectAsset, ObjectError
from dexvip.sim.objects.folder import read_folder, write_folder
from dexvip.sim.objects.loader import CONTACTDB_SUBDIR, GENERATED_SUBDIR, library_dir, load_object

CONVERTED_SOURCE = (
    "ContactDB (Brahmbhatt et al., CVPR 2019) in the MuJoCo port of GRAFF (github.com/priyankamandikal/graff, MIT), "
    "converted by python -m dexvip.sim.objects import-contactdb: the convex hulls of its pieces (at most 200 "
    "vertices each, at most 24 pieces), resting on z = 0, and 20 farthest-point samples of its human contact points"
)


def _row(asset: ObjectAsset) -> str:
    x, y, z = asset.size * 100.0
    return f"{asset.name:<20}{len(asset.pieces):>7}   {x:5.1f} x {y:5.1f} x {z:5.1f}   {asset.affordance_region}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dexvip.sim.objects", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    generate = commands.add_parser("generate", help="write generated library objects as ContactDB-format folders")
    generate.add_argument("names", nargs="*", help="generated objects to write (default: all 27)")
    generate.add_argument("--out", type=Path, default=None, help="output folder (default: <assets>/objects/generated)")
    convert = commands.add_parser("import-contactdb", help="convert ContactDB-format folders for shipping")
    convert.add_argument("folders", nargs="+", type=Path, help="ContactDB-format object folders (GRAFF's port)")
    convert.add_argument("--out", type=Path, default=None, help="output folder (default: <assets>/objects/contactdb)")
    show = commands.add_parser("show", help="load objects and print pieces, size and affordance region")
    show.add_argument("specs", nargs="+", help="library names, object folders or mesh files")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")

    header = f"{'object':<20}{'pieces':>7}   {'size x y z (cm)':<21}   affordance region"
    try:
        print(header)
        if args.command == "generate":
            out = args.out if args.out is not None else library_dir() / GENERATED_SUBDIR
            names = args.names or library.GENERATED
            for name in names:
                asset = library.build(name)
                write_folder(asset, out / name)
                print(_row(asset))
            print(f"wrote {len(names)} objects to {out}")
        elif args.command == "import-contactdb":
            out = args.out if args.out is not None else library_dir() / CONTACTDB_SUBDIR
            for folder in args.folders:
                asset = read_folder(folder)
                write_folder(asset, out / asset.name, source=CONVERTED_SOURCE)
                print(_row(asset))
            print(f"wrote {len(args.folders)} objects to {out}")
        else:
            for spec in args.specs:
                print(_row(load_object(spec)))
    except ObjectError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
