//! What every figure of the workspace draws with (`host-sim view`, the trainer's charts): the
//! series colours and the embedded font, so a figure renders the same on every machine.

use plotters::style::{register_font, FontStyle, RGBColor};
use std::sync::Once;

/// Tableau-10 colours, one per series (or UAV).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Registers DejaVu Sans (embedded from the `dejavu` crate) as plotters' "sans-serif", once
/// per process: no system font lookup.
pub fn register_sans() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        // The embedded font is a valid TrueType file; an error here would only cost text.
        let _ = register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}
