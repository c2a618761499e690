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


def false_alarm_share(text: str) -> float:
    """argparse type: a percentage of natural clips to fail, above 0 and below 50, as a share (1 -> 0.01)."""
    import argparse
    import math

    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and 0 < value < 50):
        raise argparse.ArgumentTypeError(f"expected a percentage of natural clips to fail, above 0 and below 50 "
                                         f"(e.g. 1), found {text!r}")
    return value / 100.0


def add_method_arguments(parser) -> None:
    """--method, --models, --false-alarms, --asf and --frame-rate: how every scoring command picks its method,
    its thresholds, the skeleton and the clips' rate."""
    from ..core.amc import CMU_FRAME_RATE
    from ..ensemble import METHODS
    from ..scoring import DEFAULT_METHOD

    parser.add_argument("--method", default=DEFAULT_METHOD,
                        help=f"{', '.join(METHODS)} (default {DEFAULT_METHOD}: the ensemble SLDS of the thesis plus "
                             "our dynamics and foot-contact members)")
    parser.add_argument("--models", default=None, metavar="DIR", help="folder of trained model files (default: models/)")
    parser.add_argument("--false-alarms", type=false_alarm_share, default=None, metavar="PCT",
                        help="thresholds that fail PCT%% of the natural clips of the method's validation subjects "
                             "(and flag PCT%% of their 2 s windows): 1 for a pipeline's gate, 20 to catch more "
                             "(default: the file's, at the validation's equal error rate, about 5%%)")
    parser.add_argument("--asf", default=None, metavar="FILE", help="skeleton for every clip (default: found beside it)")
    parser.add_argument("--frame-rate", type=positive_rate, default=CMU_FRAME_RATE, metavar="HZ",
                        help="frame rate of the AMC clips, which do not record it (default 120, CMU's; e.g. 24 for "
                             "clips exported from a 24 fps scene)")


def clip_error(clip, exc) -> str:
    """An error about one clip for stderr: the clip named once (``core.errors.naming``)."""
    from ..core.errors import naming

    return naming(clip, exc)


def method_or_error(args):
    """The method ``--method``/``--models`` name (its thresholds at ``--false-alarms``), or None after saying
    on stderr why it cannot be loaded (the command then exits 2)."""
    import sys

    from ..core.errors import NaturalnessError
    from ..scoring import load_method

    try:
        return load_method(args.method, args.models, false_alarms=getattr(args, "false_alarms", None))
    except NaturalnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return None
