"""Figures and tables from run and sweep dirs: ``python -m dexvip.report 'dirs=[<sweep or run>,...]' out_dir=<dir>``.
The settings are in ``conf/report.yaml``; the report itself is the package :mod:`dexvip.reporting`.
"""

from dexvip.reporting import cli


def main() -> None:
    cli.main()


if __name__ == "__main__":
    main()
