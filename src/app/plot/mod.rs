//! PNG plots of runs (the paper's Figs. 4–6, the plant comparison and the
//! sweep), drawn with `plotters` on a bitmap.
//!
//! plotters draws the lines, markers and grid; the axes, tick labels,
//! titles and legends are laid out here: ticks and their labels by
//! [`axis`] (one number of decimals per axis, log axes where asked), text
//! by [`text`] (the bundled DejaVu Sans through `ab_glyph`, with correct
//! letter spacing), and every legend in a column of its own to the right of
//! the plot area, so it never covers the data.

pub use crate::ticks as axis;
mod figs;
mod figure;
pub mod text;

pub use figs::{
    comparison, comparison_panels, comparison_signals, fig4_panels, fig4_tracking, fig5_control,
    fig6_gains, fig6_panels, hold_errors, task_signal, ComparisonTimes, DIFFERENCE_COLOR,
    PLANT_A_COLOR, PLANT_B_COLOR,
};
pub use figure::{figure, figure_grid, grid_layout, panel_layout, PanelLayout, Rect};

use crate::sim::Record;
use axis::Scale;
use plotters::prelude::*;

/// Errors while plotting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// A column the plot needs is not in the record.
    #[error("plot `{plot}`: the record has no column `{column}`")]
    MissingColumn {
        /// The plot's file name.
        plot: String,
        /// The column(s).
        column: String,
    },
    /// The drawing backend failed.
    #[error("plot `{plot}`: {message}")]
    Draw {
        /// The plot's file name.
        plot: String,
        /// What the backend said.
        message: String,
    },
    /// Writing the file failed.
    #[error("plot `{plot}`: {0}", plot = .1)]
    Io(std::io::Error, String),
}

/// One line of a panel.
pub struct Series<'a> {
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// x values.
    pub x: &'a [f64],
    /// y values.
    pub y: Vec<f64>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed (for bounds, references, and the second of two plants).
    pub dashed: bool,
    /// A marker at every point (for few points, as a sweep's).
    pub markers: bool,
    /// The markers' shape.
    pub shape: Marker,
    /// The points joined by a line (off: markers alone).
    pub line: bool,
    /// Drawn along the bottom of the plot area whatever its `y` (a mark at
    /// each `x` whose `y` is a number): for runs that have no value to
    /// plot. Its `y` does not set the axis's range.
    pub at_bottom: bool,
    /// Stroke width, px (`None`: 2, or 1 for long solid lines).
    pub width: Option<u32>,
}

/// The shape of a series' markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// A filled circle.
    #[default]
    Circle,
    /// A cross, ×.
    Cross,
    /// A filled triangle, point up.
    Triangle,
}

impl<'a> Series<'a> {
    /// A solid line without markers.
    pub fn line(label: impl Into<String>, x: &'a [f64], y: Vec<f64>, color: RGBColor) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            color,
            dashed: false,
            markers: false,
            shape: Marker::Circle,
            line: true,
            at_bottom: false,
            width: None,
        }
    }

    /// The same, `px` wide (a wide line drawn first stays visible under
    /// a narrower one that coincides with it).
    pub fn width(mut self, px: u32) -> Self {
        self.width = Some(px);
        self
    }

    /// The same, dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// The same, with a marker at every point.
    pub fn markers(mut self) -> Self {
        self.markers = true;
        self
    }

    /// The same, its markers of `shape`.
    pub fn shape(mut self, shape: Marker) -> Self {
        self.markers = true;
        self.shape = shape;
        self
    }

    /// The same, markers without a line joining them.
    pub fn points(mut self) -> Self {
        self.markers = true;
        self.line = false;
        self
    }

    /// The same, as marks along the plot area's bottom (see
    /// [`Series::at_bottom`]), without a line.
    pub fn at_bottom(mut self) -> Self {
        self.at_bottom = true;
        self.points()
    }
}

/// A panel: title, axis labels, scales and its lines.
pub struct Panel<'a> {
    /// Caption.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series<'a>>,
    /// Draw a legend (beside the plot area).
    pub legend: bool,
    /// How the x axis maps values.
    pub x_scale: Scale,
    /// How the y axis maps values (a log axis shows the positive values,
    /// down to a millionth of the largest).
    pub y_scale: Scale,
    /// A categorical x axis: category `i` at `x = i`, a tick labelled with
    /// its name (`None`: a numeric axis).
    pub x_categories: Option<Vec<String>>,
}

impl<'a> Panel<'a> {
    /// A panel with a legend and linear axes.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series<'a>>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            legend: true,
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_categories: None,
        }
    }

    /// The same with a categorical x axis of `names` (see
    /// [`Panel::x_categories`]).
    pub fn x_categories(mut self, names: Vec<String>) -> Self {
        self.x_categories = Some(names);
        self.x_scale = Scale::Linear;
        self
    }

    /// The same without a legend.
    pub fn without_legend(mut self) -> Self {
        self.legend = false;
        self
    }

    /// The same with the x axis mapped by `scale`.
    pub fn x_scale(mut self, scale: Scale) -> Self {
        self.x_scale = scale;
        self
    }

    /// The same with the y axis mapped by `scale`.
    pub fn y_scale(mut self, scale: Scale) -> Self {
        self.y_scale = scale;
        self
    }

    fn legend_entries(&self) -> impl Iterator<Item = &Series<'a>> {
        self.series
            .iter()
            .filter(move |s| self.legend && !s.label.is_empty())
    }
}

/// Palette for up to 10 distinguishable lines.
pub const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A column of `rec` or a [`PlotError::MissingColumn`].
pub fn column(rec: &Record, name: &str, plot: &str) -> Result<Vec<f64>, PlotError> {
    rec.column(name).map_err(|_| PlotError::MissingColumn {
        plot: plot.into(),
        column: name.into(),
    })
}
