"""The exceptions riskplan raises for user mistakes.

Every user-facing error derives from :class:`RiskplanError` (itself a
``ValueError``), so callers catch one type and the CLI prints the message
without a traceback.
"""


class RiskplanError(ValueError):
    """A problem with what the user gave riskplan (a file, an option, a value)."""


class ScenarioError(RiskplanError):
    """A scenario file that cannot be loaded: names the file, the key and the problem."""

    def __init__(self, source: str, key: str, problem: str):
        self.source = source
        self.key = key
        self.problem = problem
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {problem}")
