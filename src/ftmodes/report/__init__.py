"""The paper's figures (4–13), the replication table and the toroidal-vs-exact meniscus comparison.

Entry points (called by ``scripts/report.py`` and ``scripts/capillary_comparison.py``):

- :func:`ftmodes.report.build.build_report`
- :func:`ftmodes.report.capillary.capillary_comparison`
"""
