"""Where the particles are and who their neighbours are: domains, boundaries and periodic
images (:mod:`.domain`), the neighbour pairs from a k-d tree or a 1-D sort
(:mod:`.neighbours`), and the pair sums' reductions onto particles (:mod:`.pairsum`). They
import nothing of the rest of :mod:`reference`."""
