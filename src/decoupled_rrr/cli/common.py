"""What several commands share: the ``--design`` option and the design it names."""

from __future__ import annotations

from ..design import PAPER_DESIGN, Design, load_design


def design_from(args) -> Design:
    """The design of ``--design FILE``, or the paper's robot when the option is absent."""
    return load_design(args.design) if getattr(args, "design", None) else PAPER_DESIGN
