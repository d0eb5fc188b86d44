"""The version of triplex (one place: the package, the results of a campaign)."""

__version__ = "0.1.0"
