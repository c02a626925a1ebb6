"""``resilient report``: a log read back (``log_reader``) and the paper's figures drawn from it (``figures``)."""

__all__: list[str] = []
