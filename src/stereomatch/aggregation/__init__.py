"""Cost-aggregation steps (:class:`stereomatch.spec.AggregationSpec`), registered under the
entry-point group ``stereomatch.aggregations`` like the methods and costs.

The ``aggregation`` option of every method names one (or ``none``): each cost slice the method
reads is aggregated by it, disparity by disparity, after the method's own windows. The built-in:
:mod:`.cbca` (cross-based aggregation, Zhang, Lu & Lu 2009).
"""
