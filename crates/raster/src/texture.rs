//! Textures stored in linear light, sampled bilinearly with repeat wrapping.

use glam::{Vec2, Vec3};

/// An RGB texture in linear light.
#[derive(Debug, Clone)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
}

impl Texture {
    /// From sRGB-encoded RGBA8 rows; `None` if the size is zero or the data too short.
    pub fn from_srgb8_rgba(width: usize, height: usize, rgba: &[u8]) -> Option<Self> {
        if width == 0 || height == 0 || rgba.len() < width * height * 4 {
            return None;
        }
        let texels = rgba
            .chunks_exact(4)
            .take(width * height)
            .map(|p| {
                Vec3::new(
                    crate::srgb8_to_linear(p[0]),
                    crate::srgb8_to_linear(p[1]),
                    crate::srgb8_to_linear(p[2]),
                )
            })
            .collect();
        Some(Self {
            width,
            height,
            texels,
        })
    }

    /// From linear texels; `None` if sizes disagree or are zero.
    pub fn from_linear(width: usize, height: usize, texels: Vec<Vec3>) -> Option<Self> {
        (width > 0 && height > 0 && texels.len() == width * height).then_some(Self {
            width,
            height,
            texels,
        })
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        self.texels[y * self.width + x]
    }

    /// Bilinear sample at uv (v = 0 is the top row), in linear light.
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let x0 = x.floor();
        let y0 = y.floor();
        let fx = x - x0;
        let fy = y - y0;
        let (x0, y0) = (x0 as i64, y0 as i64);
        let a = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let b = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        a.lerp(b, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_blends_in_linear_light() {
        // Black and white texels: the midpoint is 0.5 linear, not sRGB 0.5.
        let t = Texture::from_srgb8_rgba(2, 1, &[0, 0, 0, 255, 255, 255, 255, 255]).unwrap();
        let mid = t.sample(Vec2::new(0.5, 0.5));
        assert!((mid.x - 0.5).abs() < 1e-6, "{mid}");
    }

    #[test]
    fn zero_sized_textures_are_refused() {
        assert!(Texture::from_srgb8_rgba(0, 4, &[]).is_none());
    }
}
