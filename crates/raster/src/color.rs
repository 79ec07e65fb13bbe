//! sRGB transfer functions.

/// sRGB-encoded byte → linear light.
pub fn srgb8_to_linear(v: u8) -> f32 {
    let c = v as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn encode(c: f32) -> f32 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// A 4096-entry encoding table: linear [0, 1] → sRGB byte.
pub(crate) struct SrgbLut([u8; 4096]);

impl SrgbLut {
    /// The table, built once per process (4096 `powf`s are not per-frame work).
    pub(crate) fn shared() -> &'static SrgbLut {
        static LUT: std::sync::OnceLock<SrgbLut> = std::sync::OnceLock::new();
        LUT.get_or_init(SrgbLut::new)
    }

    pub(crate) fn new() -> Self {
        let mut t = [0u8; 4096];
        for (i, v) in t.iter_mut().enumerate() {
            *v = (encode(i as f32 / 4095.0) * 255.0 + 0.5) as u8;
        }
        SrgbLut(t)
    }

    /// [`SrgbLut::get3`] with alpha 255: a pixel in one 4-byte store (three bytes are two).
    #[inline]
    pub(crate) fn get4(&self, c: glam::Vec3A) -> [u8; 4] {
        let [r, g, b] = self.get3(c);
        [r, g, b, 255]
    }

    /// Three channels at once: the clamp, scale and truncation in SIMD lanes (a scalar
    /// `f32 as usize` is a saturating conversion of several instructions per channel, and this
    /// is most of a resolved run's per-pixel work: scalar, a 640x480 frame took ~4 % longer).
    #[inline]
    pub(crate) fn get3(&self, c: glam::Vec3A) -> [u8; 3] {
        use wide::f32x4;
        let v = f32x4::new([c.x, c.y, c.z, 0.0]);
        // maxps gives its second operand for a NaN lane: NaN → 0, as `as` did.
        let q =
            v.fast_max(f32x4::ZERO).fast_min(f32x4::ONE) * f32x4::splat(4095.0) + f32x4::splat(0.5);
        // In 0.5..=4095.5 after the clamp, so the truncation is in range.
        let i = q.fast_trunc_int().to_array();
        let at = |k: usize| self.0[(i[k] as u32).min(4095) as usize];
        [at(0), at(1), at(2)]
    }

    #[inline]
    pub(crate) fn get(&self, c: f32) -> u8 {
        let i = (c.clamp(0.0, 1.0) * 4095.0 + 0.5) as usize;
        self.0[i.min(4095)]
    }
}

/// Linear light → sRGB byte (exact, not the table).
pub fn linear_to_srgb8(c: f32) -> u8 {
    (encode(c.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_byte() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb8_to_linear(v)), v);
        }
    }

    #[test]
    fn three_channels_read_the_table_as_one_channel_does() {
        let lut = SrgbLut::new();
        for i in -100..=1100 {
            let c = i as f32 / 1000.0;
            let v = glam::Vec3A::new(c, 1.0 - c, c * 0.37);
            assert_eq!(
                lut.get3(v),
                [lut.get(v.x), lut.get(v.y), lut.get(v.z)],
                "{v}"
            );
        }
        let odd = glam::Vec3A::new(f32::NAN, f32::INFINITY, f32::NEG_INFINITY);
        assert_eq!(lut.get3(odd), [lut.get(0.0), lut.get(1.0), lut.get(0.0)]);
    }

    #[test]
    fn the_table_agrees_with_the_formula_within_one_step() {
        let lut = SrgbLut::new();
        for i in 0..=1000 {
            let c = i as f32 / 1000.0;
            assert!((lut.get(c) as i32 - linear_to_srgb8(c) as i32).abs() <= 1);
        }
    }
}
