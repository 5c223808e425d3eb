"""Public path of the reference tables (earlier releases): :mod:`amd.core.tables` (the loaders and
the paper's Table 1) and :mod:`amd.speech.vowels` (the vowels as HL parameters), re-exported."""

from amd.core.tables import DATA_DIR, csv_source, paper_table1, read_csv
from amd.speech.vowels import (VOICE_TABLES, VOWEL_ALIASES, VOWEL_POSTURE, VOWEL_TABLES, vowel_sds,
                               vowel_table, vowel_targets)

__all__ = ["DATA_DIR", "read_csv", "csv_source", "paper_table1", "VOWEL_TABLES", "VOICE_TABLES",
           "VOWEL_ALIASES", "VOWEL_POSTURE", "vowel_table", "vowel_targets", "vowel_sds"]
