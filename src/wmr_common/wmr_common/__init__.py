"""wmr_common: the seams every wmr node shares, below every other wmr package.

rclpy-free (cores and scripts may import them):

- ``parameters``: :class:`ParameterSpec` / :class:`ParameterTable`, one table per node, and the
  Markdown tables the docs are generated from;
- ``stamps``: builtin_interfaces/Time <-> integer nanoseconds;
- ``geometry``: yaw <-> quaternion, the coordinate limit every node enforces, the check of a
  static map grid;
- ``matching``: the "N subscription(s) matched" report nodes log for their publishers;
- ``errors``: :class:`StartupError`.

With rclpy (node adapters only):

- ``ros_parameters``: :class:`ParameterBinder`, declares a table and validates every change;
- ``ros_node``: :func:`run_node`, the one ``main`` of every executable (signals, executor, exit
  codes).
"""
