"""Errors a user can cause. The CLI turns each into one line and exit status 2."""


class ExowalkError(ValueError):
    """Bad input: names the parameter (``field``) and the limit it broke."""

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class UnreachableError(ExowalkError):
    """A planned pose the legs cannot reach."""
