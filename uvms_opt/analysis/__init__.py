"""Analysis with python-control (docs/model.md §10): error dynamics (23), IDC, EKF, whole loop.

Every function returns python-control systems (``StateSpace``,
``TransferFunction``) inside typed results, so a user continues in
python-control; :mod:`.stability` and :mod:`.idc_sweep` analyse a scenario, :mod:`.report`
builds the stability and bandwidth report from them.
"""

from .error_dynamics import (
    ChannelLoop,
    ErrorDynamics,
    ErrorDynamicsPath,
    channel_loops,
    end_effector_stiffness,
    error_dynamics,
    error_dynamics_along,
)
from .estimator import EstimatorLinearization, ekf_linearization, estimator_noise
from .idc import (
    CURRENT_FREQUENCIES,
    HALF_POWER_DB,
    FilterBandwidth,
    ResidualComparison,
    bandwidth,
    discrete_residual_gain,
    error_corner,
    filter_bandwidths,
    idc_error_transfer,
    idc_filter,
    idc_noise_gain,
    predicted_residual,
    residual_comparison,
    residual_gain,
)
from .loop import (
    LoopLinearization,
    LoopPoint,
    OperatingPoints,
    SampledLoop,
    finite_difference_check,
)
from .report import (
    DEFAULT_T_VALUES,
    REPORT_KINDS,
    BandwidthAnalysis,
    Report,
    StabilityAnalysis,
    bandwidth_analysis,
    build_report,
    stability_analysis,
    write_report,
)

__all__ = [
    "CURRENT_FREQUENCIES",
    "DEFAULT_T_VALUES",
    "HALF_POWER_DB",
    "REPORT_KINDS",
    "BandwidthAnalysis",
    "ChannelLoop",
    "ErrorDynamics",
    "ErrorDynamicsPath",
    "EstimatorLinearization",
    "FilterBandwidth",
    "LoopLinearization",
    "LoopPoint",
    "OperatingPoints",
    "Report",
    "ResidualComparison",
    "SampledLoop",
    "StabilityAnalysis",
    "bandwidth",
    "bandwidth_analysis",
    "build_report",
    "channel_loops",
    "discrete_residual_gain",
    "ekf_linearization",
    "end_effector_stiffness",
    "error_corner",
    "error_dynamics",
    "error_dynamics_along",
    "estimator_noise",
    "filter_bandwidths",
    "finite_difference_check",
    "idc_error_transfer",
    "idc_filter",
    "idc_noise_gain",
    "predicted_residual",
    "residual_comparison",
    "residual_gain",
    "stability_analysis",
    "write_report",
]
