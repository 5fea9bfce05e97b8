"""Exception types of the grader.

All of them subclass :class:`ValueError`, so a caller can catch ``ValueError``
and a test can match the message.
"""

__all__ = [
    "GraderError",
    "AuthoringError",
    "MasterError",
    "LabNotFoundError",
    "SubmissionError",
    "ProtocolError",
    "SandboxError",
]


class GraderError(ValueError):
    """Base class of every error the grader raises on purpose."""


class AuthoringError(GraderError):
    """A lab definition or master notebook is malformed (names the file, cell or question)."""


class MasterError(AuthoringError):
    """The master notebook, run beside the first sandboxes, failed: the batch stops."""


class LabNotFoundError(GraderError):
    """The lab named on the command line does not exist."""


class SubmissionError(GraderError):
    """A submission cannot be read as a notebook (names the file)."""


class ProtocolError(GraderError):
    """A message from the sandbox was rejected by the strict decoder."""


class SandboxError(GraderError):
    """The sandbox could not be started or configured."""
