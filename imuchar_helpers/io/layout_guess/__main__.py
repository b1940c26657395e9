"""``python -m imuchar_helpers.io.layout_guess RECORDING [--rate HZ]``: print a starting layout."""

from imuchar_helpers.io.layout_guess.entry import main

if __name__ == "__main__":
    raise SystemExit(main())
