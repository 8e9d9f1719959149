"""The parameter table of every node of the graph, by node (and executable) name."""

from myrmex_bringup.overrides import PARAM_TABLES, param_table

__all__ = ['PARAM_TABLES', 'param_table']
