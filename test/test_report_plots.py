"""wmr_sim.report_plots: every figure has a title, axis labels with units and a legend."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from wmr_sim.mission_data import MissionData
from wmr_sim.report import read_mission
from wmr_sim.report_plots import (
    errors_figure,
    heading_figure,
    pheromone_figure,
    trajectory_figure,
    wheel_speeds_figure,
    write_plots,
)

from support.bags import write_synthetic_mission

pytestmark = pytest.mark.unit

FIGURES = [trajectory_figure, heading_figure, wheel_speeds_figure, errors_figure,
           pheromone_figure]


@pytest.fixture(scope='module')
def mission(tmp_path_factory):
    return read_mission(write_synthetic_mission(tmp_path_factory.mktemp('plots') / 'bag'))


@pytest.mark.parametrize('draw', FIGURES, ids=lambda f: f.__name__)
def test_figures_have_title_labels_with_units_and_legend(mission, draw):
    figure = draw(mission)
    axes = figure.axes[0]
    assert axes.get_title()
    for each in figure.axes:
        if each.get_label() == '<colorbar>':
            continue
        assert '[' in each.get_ylabel() and ']' in each.get_ylabel(), draw.__name__
        assert each.get_legend() is not None, draw.__name__
    assert '[' in figure.axes[-1 if draw is errors_figure else 0].get_xlabel()


def test_trajectory_legend_names_what_is_drawn(mission):
    labels = [t.get_text() for t in trajectory_figure(mission).axes[0].get_legend().texts]
    assert labels == ['obstacle (/map)', 'plan (/plan)', 'waypoints (driven plan)',
                      'robot (/odom)', 'start', 'goal']


def test_plots_are_written_as_non_trivial_pngs(mission, tmp_path):
    paths = write_plots(mission, tmp_path)
    assert [p.name for p in paths] == ['trajectory.png', 'heading.png', 'wheel_speeds.png',
                                       'errors.png', 'pheromone.png']
    for path in paths:
        image = imread(path)
        assert image.shape[0] >= 300 and image.shape[1] >= 500
        assert np.std(image[..., :3]) > 0.05  # not a blank canvas


def test_an_empty_mission_still_draws_labelled_figures(tmp_path):
    paths = write_plots(MissionData('empty'), tmp_path)
    assert [p.name for p in paths] == ['trajectory.png', 'heading.png', 'wheel_speeds.png',
                                       'errors.png']
    assert heading_figure(MissionData('empty')).axes[0].texts[0].get_text() == \
        'no /odom in this bag'
