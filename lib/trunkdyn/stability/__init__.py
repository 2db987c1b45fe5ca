"""Local dynamic stability from a single series (Chapter 2, "Analysis Background").

- :func:`embed`: method of delays (eq. 2.1).
- :func:`ami_delay`: delay at the first minimum of the average mutual information.
- :func:`fnn_dimension`: embedding dimension by global false nearest neighbours.
- :func:`max_lyapunov`: Rosenstein et al. (1993) λmax with the whole divergence curve.
"""

from .delay import AMI_BINS, AMI_SMOOTH, DelayResult, ami, ami_delay
from .dimension import (FNN_ATOL, FNN_MAX_DIM, FNN_RTOL, FNN_THRESHOLD, DimensionResult, fnn,
                        fnn_dimension)
from .embedding import embed, mean_period, nearest_neighbors
from .lyapunov import (DELAY_S, DELAY_SAMPLES, DIM, DT_S, FIT_S, HORIZON_S, SAMPLES_PER_CYCLE,
                       LyapunovResult, divergence_curve, max_lyapunov)

__all__ = ["embed", "mean_period", "nearest_neighbors", "ami", "ami_delay", "DelayResult",
           "fnn", "fnn_dimension", "DimensionResult", "max_lyapunov", "divergence_curve",
           "LyapunovResult", "AMI_BINS", "AMI_SMOOTH", "FNN_RTOL", "FNN_ATOL", "FNN_THRESHOLD", "FNN_MAX_DIM",
           "DT_S", "DIM", "DELAY_S", "DELAY_SAMPLES", "FIT_S", "HORIZON_S",
           "SAMPLES_PER_CYCLE"]
