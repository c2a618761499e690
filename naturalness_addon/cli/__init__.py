"""Command-line commands (see naturalness_addon/__main__.py)."""


def add_method_arguments(parser) -> None:
    """--method, --models and --asf: how every scoring command picks its method and skeleton."""
    from ..ensemble import METHODS
    from ..scoring import DEFAULT_METHOD

    parser.add_argument("--method", default=DEFAULT_METHOD,
                        help=f"{', '.join(METHODS)} (default {DEFAULT_METHOD}: the ensemble SLDS of the thesis plus "
                             "our dynamics and foot-contact members)")
    parser.add_argument("--models", default=None, metavar="DIR", help="folder of trained model files (default: models/)")
    parser.add_argument("--asf", default=None, metavar="FILE", help="skeleton for every clip (default: found beside it)")
