//! An image drawn at a fixed scale, with the pixel under the pointer.

use egui::{Pos2, Rect, Response, Sense, TextureHandle, Vec2, pos2};

/// A drawn image: where it is and how image coordinates map onto the screen.
pub struct Placed {
    pub response: Response,
    pub rect: Rect,
    /// Screen points per image pixel.
    pub scale: f32,
}

impl Placed {
    /// Screen position of image coordinates `(px, py)`, pixel centres at integers.
    pub fn to_screen(&self, px: f64, py: f64) -> Pos2 {
        pos2(self.rect.min.x + (px as f32 + 0.5) * self.scale, self.rect.min.y + (py as f32 + 0.5) * self.scale)
    }

    /// The image pixel under the pointer, if any.
    pub fn hovered_pixel(&self) -> Option<(u32, u32)> {
        let p = self.response.hover_pos()?;
        let (u, v) = ((p.x - self.rect.min.x) / self.scale, (p.y - self.rect.min.y) / self.scale);
        let size = self.rect.size() / self.scale;
        (u >= 0.0 && v >= 0.0 && u < size.x && v < size.y).then_some((u as u32, v as u32))
    }
}

/// Draws `texture` scaled to `width` points wide.
pub fn show(ui: &mut egui::Ui, texture: &TextureHandle, width: f32) -> Placed {
    let [w, h] = texture.size();
    let scale = width / w as f32;
    let (rect, response) = ui.allocate_exact_size(Vec2::new(w as f32, h as f32) * scale, Sense::hover());
    ui.painter().image(texture.id(), rect, Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)), egui::Color32::WHITE);
    Placed { response, rect, scale }
}

/// A row of colour swatches with labels.
pub fn legend(ui: &mut egui::Ui, entries: &[(egui::Color32, String)]) {
    ui.horizontal_wrapped(|ui| {
        for (colour, text) in entries {
            let (rect, _) = ui.allocate_exact_size(Vec2::splat(12.0), Sense::hover());
            ui.painter().rect_filled(rect, 2.0, *colour);
            ui.label(text);
            ui.add_space(6.0);
        }
    });
}

/// A horizontal colour bar from `colour(0)` to `colour(1)` with end labels.
pub fn colour_bar(ui: &mut egui::Ui, colour: impl Fn(f32) -> egui::Color32, low: &str, high: &str) {
    ui.horizontal(|ui| {
        ui.label(low);
        let (rect, _) = ui.allocate_exact_size(Vec2::new(160.0, 12.0), Sense::hover());
        let steps = 32;
        for k in 0..steps {
            let x0 = rect.min.x + rect.width() * k as f32 / steps as f32;
            let x1 = rect.min.x + rect.width() * (k + 1) as f32 / steps as f32;
            let r = Rect::from_min_max(pos2(x0, rect.min.y), pos2(x1, rect.max.y));
            ui.painter().rect_filled(r, 0.0, colour((k as f32 + 0.5) / steps as f32));
        }
        ui.label(high);
    });
}
