//! Ground-truth classes of an evaluation set (`vinepilot seg-eval`): how a mask file is read
//! into one [`Label`] a pixel.
//!
//! Two layouts. vinepilot's own (the trunk thumbnails, `render-scenes`): `NAME_mask.png`,
//! non-zero = trunk, and where present `NAME_post.png`, non-zero = post. Or a colour-coded
//! mask from another source, read through a class map (`--classes map.toml`,
//! `docs/perception.md` gives the format):
//!
//! ```toml
//! mask_suffix = "_mask.png"   # the mask of NAME.jpg is NAME + this (default "_mask.png")
//! other = "error"             # the class of a colour not listed: background, ignore or error
//! [colours]
//! "#783c14" = "trunk"         # wood
//! "#808080" = "post"
//! "#00ff00" = "background"    # leaves
//! "#000000" = "ignore"        # not labelled
//! ```

use std::collections::BTreeMap;
use std::path::Path;

/// Most colours a class map may list.
pub const MAX_COLOURS: usize = 256;

/// The class of one ground-truth pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Label {
    /// Anything that is neither trunk nor post.
    Background,
    /// Trunk (with a colour map: whatever the set calls trunk, e.g. all wood).
    Trunk,
    /// A trellis post.
    Post,
    /// Not scored (unlabelled pixels).
    Ignore,
}

/// What a colour not in the map is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum Other {
    Background,
    Ignore,
    Error,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    mask_suffix: Option<String>,
    other: Option<Other>,
    colours: BTreeMap<String, Label>,
}

/// How the masks of a set are read.
#[derive(Clone, Debug, PartialEq)]
pub enum Classes {
    /// `NAME_mask.png` (non-zero = trunk) and, where present, `NAME_post.png` (non-zero = post).
    Vinepilot,
    /// Colour-coded masks `NAME` + `mask_suffix`, each colour a class.
    Colours {
        /// The mask file's name after the image's stem.
        mask_suffix: String,
        /// (RGB, class), sorted by colour.
        colours: Vec<([u8; 3], Label)>,
        /// The class of colours not listed (`None`: an error).
        other: Option<Label>,
    },
}

fn parse_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
}

impl Classes {
    /// Reads a class map (TOML); errors name the file and what was expected.
    pub fn from_path(path: &Path) -> Result<Self, String> {
        let text =
            crate::limits::read_bounded(path, crate::limits::MAX_CLASS_MAP_BYTES, "class map")?;
        let text = String::from_utf8(text)
            .map_err(|_| format!("{}: the class map is not UTF-8 text", path.display()))?;
        Self::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Parses a class map.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let f: MapFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| {
                    let before = text.get(..s.start).unwrap_or(text);
                    format!("line {}: ", before.matches('\n').count() + 1)
                })
                .unwrap_or_default();
            format!(
                "{line}not a class map ({}); expected [colours] \"#rrggbb\" = \"trunk\" | \"post\" | \"background\" | \"ignore\"",
                e.message()
            )
        })?;
        if f.colours.is_empty() || f.colours.len() > MAX_COLOURS {
            return Err(format!(
                "[colours] lists {} colours, expected 1–{MAX_COLOURS}",
                f.colours.len()
            ));
        }
        let mut colours = Vec::new();
        for (k, v) in &f.colours {
            let c = parse_colour(k)
                .ok_or_else(|| format!("colour {k:?}: expected \"#rrggbb\" (six hex digits)"))?;
            if colours.iter().any(|(d, _)| *d == c) {
                return Err(format!("colour {k:?} is listed twice"));
            }
            colours.push((c, *v));
        }
        colours.sort_by_key(|(c, _)| *c);
        let mask_suffix = f.mask_suffix.unwrap_or_else(|| "_mask.png".into());
        if mask_suffix.is_empty()
            || mask_suffix.contains(['/', '\\'])
            || mask_suffix.to_ascii_lowercase().ends_with(".jpg")
        {
            return Err(format!(
                "mask_suffix {mask_suffix:?}: expected a file-name ending such as \"_mask.png\" (not a folder, not .jpg: the images are the .jpg files)"
            ));
        }
        Ok(Self::Colours {
            mask_suffix,
            colours,
            other: match f.other.unwrap_or(Other::Error) {
                Other::Background => Some(Label::Background),
                Other::Ignore => Some(Label::Ignore),
                Other::Error => None,
            },
        })
    }

    /// The mask file's name for the image stem `stem`.
    pub fn mask_name(&self, stem: &str) -> String {
        format!("{stem}{}", self.mask_suffix())
    }

    /// What follows an image's stem in its mask's file name.
    pub fn mask_suffix(&self) -> &str {
        match self {
            Self::Vinepilot => "_mask.png",
            Self::Colours { mask_suffix, .. } => mask_suffix,
        }
    }

    /// The labels of the mask `mask` (`w`×`h` expected), one a pixel.
    pub fn labels(&self, mask: &Path, w: u32, h: u32) -> Result<Vec<Label>, String> {
        let img = crate::limits::open_image(mask, "mask")?;
        if (img.width(), img.height()) != (w, h) {
            return Err(format!(
                "{}: mask is {}x{}, image is {w}x{h}",
                mask.display(),
                img.width(),
                img.height()
            ));
        }
        match self {
            Self::Vinepilot => {
                let trunk = img.to_luma8().into_raw();
                let post_path = post_mask_path(mask);
                let post = match post_path.as_deref().filter(|p| p.exists()) {
                    Some(p) => {
                        let pi = crate::limits::open_image(p, "post mask")?;
                        if (pi.width(), pi.height()) != (w, h) {
                            return Err(format!(
                                "{}: post mask is {}x{}, image is {w}x{h}",
                                p.display(),
                                pi.width(),
                                pi.height()
                            ));
                        }
                        Some(pi.to_luma8().into_raw())
                    }
                    None => None,
                };
                Ok(trunk
                    .iter()
                    .enumerate()
                    .map(|(i, &t)| {
                        if t > 0 {
                            Label::Trunk
                        } else if post.as_ref().is_some_and(|p| p[i] > 0) {
                            Label::Post
                        } else {
                            Label::Background
                        }
                    })
                    .collect())
            }
            Self::Colours { colours, other, .. } => {
                let rgb = img.to_rgb8();
                let mut out = Vec::with_capacity((w * h) as usize);
                for (i, px) in rgb.pixels().enumerate() {
                    let c = px.0;
                    match colours.binary_search_by_key(&c, |(k, _)| *k) {
                        Ok(k) => out.push(colours[k].1),
                        Err(_) => match other {
                            Some(l) => out.push(*l),
                            None => {
                                return Err(format!(
                                    "{}: pixel ({}, {}) has colour #{:02x}{:02x}{:02x}, which the class map does not list (set other = \"background\" or \"ignore\" to accept it)",
                                    mask.display(),
                                    i as u32 % w,
                                    i as u32 / w,
                                    c[0],
                                    c[1],
                                    c[2]
                                ));
                            }
                        },
                    }
                }
                Ok(out)
            }
        }
    }
}

/// `NAME_post.png` beside `NAME_mask.png`.
fn post_mask_path(mask: &Path) -> Option<std::path::PathBuf> {
    let name = mask.file_name()?.to_str()?;
    let stem = name.strip_suffix("_mask.png")?;
    Some(mask.with_file_name(format!("{stem}_post.png")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_class_map_reads_colours_and_refuses_what_it_cannot() {
        let e = Classes::from_toml("[colours]\n\"#123456\" = \"trunk\"\nx = 1\n").unwrap_err();
        assert!(e.starts_with("line 3:"), "{e}");
        let c = Classes::from_toml(
            "other = \"ignore\"\n[colours]\n\"#783C14\" = \"trunk\"\n\"#808080\" = \"post\"\n",
        )
        .unwrap();
        assert_eq!(c.mask_name("a"), "a_mask.png");
        let Classes::Colours { colours, other, .. } = &c else {
            panic!("a colour map")
        };
        assert_eq!(colours[0], ([0x78, 0x3c, 0x14], Label::Trunk));
        assert_eq!(*other, Some(Label::Ignore));
        for bad in [
            "[colours]\n\"#12345\" = \"trunk\"\n",
            "[colours]\n\"#123456\" = \"wood\"\n",
            "[colours]\n",
            "mask_suffix = \"\"\n[colours]\n\"#123456\" = \"trunk\"\n",
            "colour = 1\n[colours]\n\"#123456\" = \"trunk\"\n",
            "mask_suffix = \"_m.JPG\"\n[colours]\n\"#123456\" = \"trunk\"\n",
            "[colours]\n\"#aaaaaa\" = \"trunk\"\n\"#AAAAAA\" = \"post\"\n",
        ] {
            assert!(Classes::from_toml(bad).is_err(), "{bad}");
        }
    }
}
