"""``python -m hybridcv ...``: the same as the ``hybridcv`` console script."""

from hybridcv.cli.app import main

if __name__ == "__main__":
    raise SystemExit(main())
