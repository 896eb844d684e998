//! The panels: each draws from the state and returns the commands its
//! widgets asked for. Widget helpers shared by them live here.

pub mod image;
pub mod menu;
pub mod settings;
pub mod stats;

use eframe::egui;

pub(crate) fn labelled_drag<T: egui::emath::Numeric>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut T,
    range: std::ops::RangeInclusive<T>,
    tip: &str,
) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        ui.add(egui::DragValue::new(value).range(range).speed(1.0))
            .labelled_by(l.id)
            .on_hover_text(tip);
    });
}

pub(crate) fn row(ui: &mut egui::Ui, k: &str, v: String) {
    ui.label(k);
    ui.label(v);
    ui.end_row();
}

pub(crate) fn colour(c: [u8; 3]) -> egui::Color32 {
    egui::Color32::from_rgb(c[0], c[1], c[2])
}
