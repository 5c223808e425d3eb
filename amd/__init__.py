"""`amd`: Autonomous mental development in high-dimensional context and action spaces.

A reproducible implementation of Joshi & Weng (2003), *Neural Networks* 16, 701–710,
cited throughout as ``[JW03, Sec. x, Eq. n]``. Each module holds one concept of the paper and
names the book chapter (notebook) that explains it.
"""

__version__ = "0.1.0"
