"""The one table of integrator status codes (compiled kernels and their Python callers).

Every compiled kernel returns one of these integers; Python code turns them into words with
:data:`NAMES` / :func:`describe` and never compares against bare numbers.

=====  ==================  ==========================================================
code   name                meaning
=====  ==================  ==========================================================
0      ``ok``              the requested interval was integrated
1      ``drive-contact``   the drive body centre w_c reached the gap (or the threshold)
2      ``sense-contact``   the sense body centre v_c reached the gap (or the threshold)
3      ``underflow``       the adaptive step size fell below its floor away from contact
4      ``max-steps``       the step budget ran out
5      ``non-finite``      a state became NaN or infinite
=====  ==================  ==========================================================

Electrode contact is an *outcome* (the word used in results is ``"contact"``, with the axis
where it matters), never an exception.
"""

from __future__ import annotations

__all__ = [
    "DRIVE_CONTACT",
    "MAX_STEPS",
    "NAMES",
    "NONFINITE",
    "OK",
    "SENSE_CONTACT",
    "UNDERFLOW",
    "describe",
    "is_contact",
]

OK = 0
DRIVE_CONTACT = 1
SENSE_CONTACT = 2
UNDERFLOW = 3
MAX_STEPS = 4
NONFINITE = 5

NAMES = {
    OK: "ok",
    DRIVE_CONTACT: "drive-contact",
    SENSE_CONTACT: "sense-contact",
    UNDERFLOW: "underflow",
    MAX_STEPS: "max-steps",
    NONFINITE: "non-finite",
}

_TEXT = {
    OK: "integrated",
    DRIVE_CONTACT: "the drive body centre reached the electrode gap (contact)",
    SENSE_CONTACT: "the sense body centre reached the electrode gap (contact)",
    UNDERFLOW: "the step size underflowed away from contact",
    MAX_STEPS: "the step budget ran out",
    NONFINITE: "the state became non-finite",
}


def is_contact(code: int) -> bool:
    """True for the two contact codes.

    Parameters
    ----------
    code : int
        A status code of :mod:`beamgyro.numerics.status`.

    Returns
    -------
    bool
        True for the two contact codes.
    """
    return int(code) in (DRIVE_CONTACT, SENSE_CONTACT)


def describe(code: int) -> str:
    """One readable sentence for a status code.

    Parameters
    ----------
    code : int
        A status code of :mod:`beamgyro.numerics.status`.

    Returns
    -------
    str
        One readable sentence.
    """
    try:
        return _TEXT[int(code)]
    except KeyError:
        raise ValueError(f"unknown integrator status code {code!r}") from None
