"""Figure helpers, one module per book chapter. Each takes ``ax=None`` and returns what it drew."""
