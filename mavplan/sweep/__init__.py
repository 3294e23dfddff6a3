"""Many seeded flights, local or on Dask: ``engine.fly_many`` (the one way to fly many flights), seeded weather
(``draws``), the results file (``results``), the table (``stats``), a sweep campaign (``campaign``) and the
plan-until-flown-safe loop of ``mavplan plan --validate`` (``until_safe``).  Nothing is imported here, so
``import mavplan`` stays light; dask itself is imported only when a sweep starts a cluster."""
