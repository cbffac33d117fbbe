"""The engines over the problem registry, which never name a problem: the convergence
suite (``suite``: runs, their cache, the external codes' runs), the verdicts of its rows
(``verdicts``), its report (``report``), the judgement of another code's snapshot or
series (``check``: the one comparison every run gets) and ladder (``converge``), and the
stress studies (``stress``, whose cases the problems declare).

It may import every layer below ``commands``; ``commands`` import it.
"""
