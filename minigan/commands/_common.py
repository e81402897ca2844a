"""What every command shares: the error class the CLI prints as one line, and argument checks.

It lives here, below both `minigan.cli` and the command modules, so that neither imports the other
to reach it; `minigan.cli.CLIError` is the same class.
"""


class CLIError(Exception):
    """An error meant for the user: printed as one line, exit status 2."""


def check_positive(args, names):
    """A CLIError naming the first option in `names` whose value is given and not positive."""
    for name in names:
        value = getattr(args, name, None)
        if value is not None and value <= 0:
            raise CLIError(f"--{name.replace('_', '-')} must be positive, got {value}")


def add_truncation_option(parser, what):
    """`--truncation T` for a command that draws latent codes (`what` the command's samples)."""
    parser.add_argument("--truncation", type=float, metavar="T",
                        help=f"draw {what} from latent codes with every entry redrawn until |z_i| < T (the "
                             "truncation trick of Brock et al. 2019, not in the paper): more recognisable, "
                             "less varied motions; T >= 0.1 (default: plain N(0, I) codes)")


def check_truncation(args):
    """args.truncation checked (a CLIError below the bound); None when not given or inf."""
    from minigan.sampling import check_truncation as check  # the one rule, kept with the sampling

    try:
        return check(args.truncation, "--truncation")
    except ValueError as exc:
        raise CLIError(str(exc)) from None
