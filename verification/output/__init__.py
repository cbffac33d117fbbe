"""Writing results (the bottom layer of :mod:`verification`): atomic files and JSON
(``jsonio``), JUnit XML (``junit``), plots with the Agg backend (``plotting``) and
progress bars (``progress``). It imports nothing of sphverify; every layer may import it."""
