"""Baselines the benchmark and the tests compare aquajax against: the readable plain-Python oracle
(``loop``), the same algorithm written for speed (``fastloop``) and in C (``loop.c``)."""
