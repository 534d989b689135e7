"""What a plan's poses are checked for: poses a fixator can take and away from singularities,
doubtful measurements, and, at every step of the path, the figures of point speeds, bone ends,
strut clearance and joint angles (held against their limits by
:mod:`gsfixator_core.planning.path_limits`); and what a check-up finds on the struts."""
