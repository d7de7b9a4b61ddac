"""airship-sitl campaigns: many in-process lockstep flights under drawn uncertainty, on Dask distributed."""
