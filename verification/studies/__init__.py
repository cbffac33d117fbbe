"""Studies that run many simulations or files and judge them: the convergence suite
and its report, ``converge`` (a convergence study of another code's snapshots), the
expected bands behind every verdict, and the stress tests."""
