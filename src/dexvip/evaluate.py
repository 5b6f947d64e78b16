"""Evaluate a trained policy with the paper's protocol: ``python -m dexvip.evaluate checkpoint=<run>/checkpoints/last.pt``
(or ``sweep=<dir>`` for every run of a sweep). The settings are in ``conf/evaluate.yaml``; the evaluation itself
is the package :mod:`dexvip.evaluation`.
"""

from dexvip.evaluation import cli


def main() -> None:
    cli.main()


if __name__ == "__main__":
    main()
