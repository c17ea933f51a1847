"""``python -m pulslam``: the same as the ``pulslam`` command."""

from pulslam.cli import main

if __name__ == "__main__":
    main()
