"""``python -m hyperbary.cli``: the command line (as ``python -m hyperbary``)."""

from . import main

if __name__ == "__main__":
    main()
