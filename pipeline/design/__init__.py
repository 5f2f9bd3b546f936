"""Where to put the markings: the layout of K floor markings that keeps a robot's estimate best
along its planned path (beyond the paper, which takes the markings as given).

* :mod:`~pipeline.design.nominal`: the planned path driven without noise;
* :mod:`~pipeline.design.crossings`: where that path crosses a layout's markings;
* :mod:`~pipeline.design.objective`: the filter's expected covariance along it (the score);
* :mod:`~pipeline.design.error`: a pose-only filter's error covariance along it (its score);
* :mod:`~pipeline.design.layouts`: layouts as points of a unit cube, and the constraints;
* :mod:`~pipeline.design.search`: CMA-ES over the cube, with restarts;
* :mod:`~pipeline.design.validation`: Monte Carlo on robots drawn from the prior;
* :mod:`~pipeline.design.plan`: the whole design, search then validation.
"""
