"""Command-line commands (see naturalness_addon/__main__.py)."""


def add_method_arguments(parser) -> None:
    """--method, --models and --asf: how every scoring command picks its method and skeleton."""
    parser.add_argument("--method", default="ens-hmm",
                        help="naive_bayes, mog, ens-mog, hmm, ens-hmm, slds or ens-slds (default ens-hmm)")
    parser.add_argument("--models", default=None, metavar="DIR", help="folder of trained model files (default: models/)")
    parser.add_argument("--asf", default=None, metavar="FILE", help="skeleton for every clip (default: found beside it)")
