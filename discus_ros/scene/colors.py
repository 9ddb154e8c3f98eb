"""
Colours of the station's groups, shared by the plots and the markers.

Group number *k* (its place in ``System.groups``, the order in which groups
first appear in the model) is drawn in ``GROUP_COLORS[k mod 10]``, matplotlib's
tab10 palette; a primitive's own ``color`` (docs/model-format.md) overrides it.
"""

#: Colours (RGB, 0..1) given to the groups in the order of ``System.groups`` (matplotlib's
#: tab10 palette); the plots and the markers use the same ones.
GROUP_COLORS = (
    (0.122, 0.467, 0.706), (1.000, 0.498, 0.055), (0.173, 0.627, 0.173),
    (0.839, 0.153, 0.157), (0.580, 0.404, 0.741), (0.549, 0.337, 0.294),
    (0.890, 0.467, 0.761), (0.498, 0.498, 0.498), (0.737, 0.741, 0.133),
    (0.090, 0.745, 0.812),
)


def group_color(index):
    """Return the RGB colour of group number ``index`` (cycling through :data:`GROUP_COLORS`)."""
    return GROUP_COLORS[index % len(GROUP_COLORS)]
