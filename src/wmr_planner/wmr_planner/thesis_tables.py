"""The thesis's path-planning results (section 4.2), transcribed with their table numbers.

Lengths are metres, CPU times seconds (MATLAB profiler totals of the whole ACO script). Where
two tables disagree both are kept as printed; docs/thesis-notes.md says which value is used.
"""

from __future__ import annotations

__all__ = ['TABLE_4_7', 'TABLE_4_9', 'TABLE_4_10', 'TABLE_4_11', 'TABLE_4_12']

# Table 4.7: path length [m], five simulations per number of obstacles (1..10).
TABLE_4_7: dict[int, tuple[float, ...]] = {
    1: (48.0416, 52.2843, 46.8701, 53.6985, 50.5269),
    2: (48.2843, 49.1129, 50.8701, 46.0416, 45.4558),
    3: (40.6274, 48.0416, 51.1127, 50.8701, 48.5269),
    4: (49.6985, 44.2843, 50.2843, 48.0416, 43.2132),
    5: (49.4558, 46.0416, 49.4558, 47.1127, 45.4558),
    6: (48.2843, 47.6274, 45.8701, 46.8701, 45.4559),
    7: (47.4558, 41.4558, 44.6274, 47.4558, 52.0416),
    8: (41.4558, 46.6274, 47.6985, 41.6985, 42.2843),
    9: (48.2843, 50.6274, 45.0416, 44.2843, 47.6985),
    10: (48.0416, 40.0416, 49.2843, 45.6985, 44.6274),
}

# Table 4.9: CPU time [s], five simulations per number of obstacles.
TABLE_4_9: dict[int, tuple[float, ...]] = {
    1: (2017, 1996, 2001, 1999, 1999),
    2: (2010, 1991, 1989, 1993, 1992),
    3: (2009, 1990, 1984, 2289, 1980),
    4: (1996, 1989, 1983, 1983, 1976),
    5: (1996, 1986, 2003, 1979, 1980),
    6: (1979, 1982, 1978, 1969, 1972),
    7: (1982, 1983, 1971, 1974, 1972),
    8: (1977, 1974, 1970, 1964, 1969),
    9: (1979, 1971, 1964, 1957, 1957),
    10: (1963, 1965, 1970, 1948, 1952),
}

# Table 4.10: path length [m], ten simulations for 1, 5 and 10 obstacles.
TABLE_4_10: dict[int, tuple[float, ...]] = {
    1: (48.0416, 52.2843, 46.8701, 53.6985, 50.5269, 52.7696, 45.4558, 58.8701, 55.1127,
        47.3553),
    5: (49.4558, 46.0416, 39.4558, 47.1127, 45.4559, 45.6985, 52.5269, 46.0416, 50.5269,
        45.6985),
    10: (48.0416, 40.0416, 50.2843, 45.6985, 44.6274, 45.6985, 44.6274, 47.1127, 46.8701,
         47.3553),
}

# Table 4.11: CPU time [s], ten simulations for 1, 5 and 10 obstacles.
TABLE_4_11: dict[int, tuple[float, ...]] = {
    1: (2017, 1996, 2001, 1999, 2012, 2003, 2007, 2010, 2008, 2005),
    5: (1996, 1986, 2003, 1979, 1980, 1979, 1986, 1982, 1980, 1998),
    10: (1963, 1965, 1970, 1948, 1952, 1953, 1967, 1962, 1964, 1964),
}

# Table 4.12: path length [m] compared with other authors, by number of obstacles.
TABLE_4_12: dict[str, dict[int, float]] = {
    'H.M. Zhang [64]': {1: 45.3570},
    'Brand [103]': {2: 39.0},
    'thesis': {1: 45.4558, 2: 45.45, 5: 39.4558, 10: 40.0416},
}
