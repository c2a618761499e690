"""Command-line commands (see naturalness_addon/__main__.py)."""


def positive_rate(text: str) -> float:
    """argparse type: a frame rate in Hz above 0."""
    import argparse
    import math

    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a frame rate in Hz above 0, found {text!r}")
    return value


def add_method_arguments(parser) -> None:
    """--method, --models, --asf and --frame-rate: how every scoring command picks its method, skeleton and
    the clips' rate."""
    from ..core.amc import CMU_FRAME_RATE
    from ..ensemble import METHODS
    from ..scoring import DEFAULT_METHOD

    parser.add_argument("--method", default=DEFAULT_METHOD,
                        help=f"{', '.join(METHODS)} (default {DEFAULT_METHOD}: the ensemble SLDS of the thesis plus "
                             "our dynamics and foot-contact members)")
    parser.add_argument("--models", default=None, metavar="DIR", help="folder of trained model files (default: models/)")
    parser.add_argument("--asf", default=None, metavar="FILE", help="skeleton for every clip (default: found beside it)")
    parser.add_argument("--frame-rate", type=positive_rate, default=CMU_FRAME_RATE, metavar="HZ",
                        help="frame rate of the AMC clips, which do not record it (default 120, CMU's; e.g. 24 for "
                             "clips exported from a 24 fps scene)")


def method_or_error(args):
    """The method ``--method``/``--models`` name, or None after saying on stderr why it cannot be loaded (the
    command then exits 2)."""
    import sys

    from ..core.errors import NaturalnessError
    from ..scoring import load_method

    try:
        return load_method(args.method, args.models)
    except NaturalnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return None
