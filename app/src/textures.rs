//! Textures of the images the views draw, uploaded again only when what they show changes.

use std::collections::HashMap;

use egui::{ColorImage, TextureHandle, TextureOptions};

/// Textures by name, each with the key of the data it was made from.
#[derive(Default)]
pub struct Textures {
    entries: HashMap<String, (u64, TextureHandle)>,
}

impl Textures {
    /// The texture `name` for data `key`; `make` draws the image when the key changed.
    pub fn get(
        &mut self,
        ctx: &egui::Context,
        name: &str,
        key: u64,
        options: TextureOptions,
        make: impl FnOnce() -> ColorImage,
    ) -> TextureHandle {
        match self.entries.get_mut(name) {
            Some((k, handle)) if *k == key => handle.clone(),
            Some((k, handle)) => {
                handle.set(make(), options);
                *k = key;
                handle.clone()
            }
            None => {
                let handle = ctx.load_texture(name, make(), options);
                self.entries.insert(name.to_string(), (key, handle.clone()));
                handle
            }
        }
    }
}

/// A key from hashable parts.
pub fn key_of(parts: impl std::hash::Hash) -> u64 {
    use std::hash::{BuildHasher, BuildHasherDefault, DefaultHasher};
    BuildHasherDefault::<DefaultHasher>::default().hash_one(parts)
}
