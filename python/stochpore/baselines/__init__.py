"""Reference implementations written independently of the engine, for checks and
benchmarks, not for production runs: numpy Euler-Maruyama ensembles of the pore
(:mod:`stochpore.baselines.pore`) and of the flow rule
(:mod:`stochpore.baselines.flow`), a numpy Heun method-of-lines ensemble of the thermal
pore (:mod:`stochpore.baselines.thermal`), and a Fokker-Planck solver of the quasi-static
pore's density (:mod:`stochpore.baselines.fokker_planck`, needs scipy)."""
