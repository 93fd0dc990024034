"""Monte Carlo campaigns: dispersion files, batched dispersed flights and the
Dask driver.  Only the command line imports this layer.
"""

__all__ = []
