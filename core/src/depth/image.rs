//! The borrowed buffers that reliable depth reads ([`super`], the paper's Algorithm 2 and the
//! robust mask median): a depth image in metres (`f32`) or in raw `u16` units with a scale, an
//! instance mask (any non-zero pixel, or the pixels of one label of
//! [`crate::instance::extract`]), the inclusive pixel rectangle, and the input errors; and the
//! reads Algorithm 2's growing window makes of an image: the window round a pixel clipped to
//! the image, the pixels of a rectangle (inside a mask, if given), and the ring a grown window
//! adds to the one before it, so each pixel is read once. A constructor checks the buffer's length against `width·height`; after it returned `Ok`, no
//! accessor panics on any pixel.

/// Errors of depth estimation; all are input errors except [`DepthError::NoValidDepth`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DepthError {
    /// Width or height was zero.
    ZeroSize,
    /// The buffer length was not `width·height`.
    LengthMismatch {
        /// `width·height`.
        expected: usize,
        /// The buffer's length.
        actual: usize,
    },
    /// The raw-depth scale was not finite and positive.
    BadScale,
    /// The pixel (or the whole region of interest) lies outside the image.
    PixelOutside,
    /// The mask's size differs from the depth image's.
    MaskSizeMismatch,
    /// No window up to the size limit held enough valid depth.
    NoValidDepth,
}

impl core::fmt::Display for DepthError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::ZeroSize => f.write_str("depth image has zero width or height"),
            Self::LengthMismatch { expected, actual } => {
                write!(
                    f,
                    "depth buffer has {actual} samples, expected width*height = {expected}"
                )
            }
            Self::BadScale => {
                f.write_str("depth scale must be finite and positive (metres per unit)")
            }
            Self::PixelOutside => f.write_str("pixel lies outside the depth image"),
            Self::MaskSizeMismatch => f.write_str("mask size differs from depth image size"),
            Self::NoValidDepth => f.write_str("no valid depth near the pixel"),
        }
    }
}

impl core::error::Error for DepthError {}

#[derive(Clone, Copy, Debug)]
enum Samples<'a> {
    Metres(&'a [f32]),
    Raw {
        data: &'a [u16],
        metres_per_unit: f32,
    },
}

/// A borrowed, row-major depth image.
#[derive(Clone, Copy, Debug)]
pub struct DepthImage<'a> {
    samples: Samples<'a>,
    pub(super) width: u32,
    pub(super) height: u32,
}

/// A borrowed, row-major instance mask of the depth image's size: non-zero = trunk, or, from
/// [`Mask::labelled`], only the pixels carrying one instance label.
#[derive(Clone, Copy, Debug)]
pub struct Mask<'a> {
    data: &'a [u8],
    pub(super) width: u32,
    pub(super) height: u32,
    label: Option<u8>,
}

/// An inclusive pixel rectangle: columns `x0..=x1`, rows `y0..=y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PixelRect {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// Last column (inclusive).
    pub x1: u32,
    /// Last row (inclusive).
    pub y1: u32,
}

fn check_len(len: usize, width: u32, height: u32) -> Result<(), DepthError> {
    if width == 0 || height == 0 {
        return Err(DepthError::ZeroSize);
    }
    let expected = (width as usize).saturating_mul(height as usize);
    if len != expected {
        return Err(DepthError::LengthMismatch {
            expected,
            actual: len,
        });
    }
    Ok(())
}

impl<'a> DepthImage<'a> {
    /// A depth image in metres (`f32`; NaN or 0 = no return).
    pub fn metres(data: &'a [f32], width: u32, height: u32) -> Result<Self, DepthError> {
        check_len(data.len(), width, height)?;
        Ok(Self {
            samples: Samples::Metres(data),
            width,
            height,
        })
    }

    /// A raw depth image (`u16`, 0 = no return) with `metres_per_unit` (0.001 for millimetres).
    pub fn raw(
        data: &'a [u16],
        width: u32,
        height: u32,
        metres_per_unit: f32,
    ) -> Result<Self, DepthError> {
        check_len(data.len(), width, height)?;
        if !(metres_per_unit.is_finite() && metres_per_unit > 0.0) {
            return Err(DepthError::BadScale);
        }
        Ok(Self {
            samples: Samples::Raw {
                data,
                metres_per_unit,
            },
            width,
            height,
        })
    }

    /// Width, pixels.
    pub const fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub const fn height(&self) -> u32 {
        self.height
    }

    /// The depth at (`x`, `y`) in metres, as stored (NaN if off the image; may be invalid).
    pub fn metres_at(&self, x: u32, y: u32) -> f32 {
        if x >= self.width || y >= self.height {
            return f32::NAN;
        }
        let i = y as usize * self.width as usize + x as usize;
        match self.samples {
            Samples::Metres(d) => d.get(i).copied().unwrap_or(f32::NAN),
            Samples::Raw {
                data,
                metres_per_unit,
            } => data
                .get(i)
                .map_or(f32::NAN, |&r| r as f32 * metres_per_unit),
        }
    }

    /// Calls `f` with the depth (metres, possibly invalid) of every pixel of row `y`, columns
    /// `x0..=x1`, skipping pixels whose `mask` entry (same columns) is 0. Out-of-range parts
    /// are skipped.
    fn visit_row(
        &self,
        y: u32,
        x0: u32,
        x1: u32,
        mask: Option<&Mask<'_>>,
        f: &mut impl FnMut(f32),
    ) {
        if y >= self.height || x0 > x1 || x0 >= self.width {
            return;
        }
        let x1 = x1.min(self.width - 1);
        let start = y as usize * self.width as usize + x0 as usize;
        let end = start + (x1 - x0) as usize + 1;
        let mask_row = mask.and_then(|m| m.data.get(start..end));
        if mask.is_some() && mask_row.is_none() {
            return;
        }
        // One tight loop per (sample type, masked or not): this runs for every depth pixel.
        match (self.samples, mask_row) {
            (Samples::Metres(d), None) => {
                d.get(start..end).unwrap_or(&[]).iter().for_each(|&z| f(z))
            }
            (Samples::Metres(d), Some(m)) => {
                for (&z, &k) in d.get(start..end).unwrap_or(&[]).iter().zip(m) {
                    if mask.is_some_and(|m| m.inside(k)) {
                        f(z)
                    }
                }
            }
            (
                Samples::Raw {
                    data,
                    metres_per_unit,
                },
                None,
            ) => data
                .get(start..end)
                .unwrap_or(&[])
                .iter()
                .for_each(|&r| f(r as f32 * metres_per_unit)),
            (
                Samples::Raw {
                    data,
                    metres_per_unit,
                },
                Some(m),
            ) => {
                for (&r, &k) in data.get(start..end).unwrap_or(&[]).iter().zip(m) {
                    if mask.is_some_and(|m| m.inside(k)) {
                        f(r as f32 * metres_per_unit)
                    }
                }
            }
        }
    }

    /// Visits every pixel of `rect` (rows top to bottom), masked as in `visit_row`.
    pub(super) fn visit_rect(
        &self,
        rect: PixelRect,
        mask: Option<&Mask<'_>>,
        f: &mut impl FnMut(f32),
    ) {
        for y in rect.y0..=rect.y1 {
            self.visit_row(y, rect.x0, rect.x1, mask, f);
        }
    }

    /// Visits the pixels of `new` that are not in `old` (`old ⊆ new`), in row order.
    pub(super) fn visit_ring(
        &self,
        old: Option<PixelRect>,
        new: PixelRect,
        f: &mut impl FnMut(f32),
    ) {
        let Some(old) = old else {
            return self.visit_rect(new, None, f);
        };
        for y in new.y0..=new.y1 {
            if (old.y0..=old.y1).contains(&y) {
                if new.x0 < old.x0 {
                    self.visit_row(y, new.x0, old.x0 - 1, None, f);
                }
                if new.x1 > old.x1 {
                    self.visit_row(y, old.x1 + 1, new.x1, None, f);
                }
            } else {
                self.visit_row(y, new.x0, new.x1, None, f);
            }
        }
    }

    /// The square window of half-width `half` around (`x`, `y`), clipped to the image.
    pub(super) fn window(&self, x: u32, y: u32, half: u32) -> PixelRect {
        PixelRect {
            x0: x.saturating_sub(half),
            y0: y.saturating_sub(half),
            x1: x.saturating_add(half).min(self.width - 1),
            y1: y.saturating_add(half).min(self.height - 1),
        }
    }

    pub(super) fn covers_image(&self, r: PixelRect) -> bool {
        r.x0 == 0 && r.y0 == 0 && r.x1 == self.width - 1 && r.y1 == self.height - 1
    }
}

impl<'a> Mask<'a> {
    /// A mask of `width` × `height` pixels (non-zero = inside the instance).
    pub fn new(data: &'a [u8], width: u32, height: u32) -> Result<Self, DepthError> {
        check_len(data.len(), width, height)?;
        Ok(Self {
            data,
            width,
            height,
            label: None,
        })
    }

    /// The pixels of a label image (see [`crate::instance::extract`]) that carry `label`.
    pub fn labelled(
        data: &'a [u8],
        width: u32,
        height: u32,
        label: u8,
    ) -> Result<Self, DepthError> {
        check_len(data.len(), width, height)?;
        Ok(Self {
            data,
            width,
            height,
            label: Some(label),
        })
    }

    /// True if a mask value `v` is inside this mask.
    fn inside(&self, v: u8) -> bool {
        match self.label {
            None => v != 0,
            Some(l) => v == l,
        }
    }
}
