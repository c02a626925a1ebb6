"""``resilient run``: a dry run of a script on our ``rps`` (``dry_run``) and its summary told in words (``words``)."""

__all__: list[str] = []
