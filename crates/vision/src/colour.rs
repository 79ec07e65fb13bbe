//! Colour: Y′CbCr → RGB by the stream's matrix and range, and RGB → CIELAB (spec §8.4).

/// The Y′CbCr matrix of a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Matrix {
    /// ITU-R BT.601 (SD).
    Bt601,
    /// ITU-R BT.709 (HD).
    Bt709,
    /// ITU-R BT.2020 non-constant luminance.
    Bt2020,
}

/// How a stream's samples map to colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colour {
    /// Matrix.
    pub matrix: Matrix,
    /// Full range (0–255) rather than limited (16–235/240).
    pub full_range: bool,
}

impl Colour {
    /// From an H.273 matrix_coefficients code point; unknown or unspecified values take
    /// ffmpeg's guess by size (BT.709 from 720 lines up, BT.601 below).
    pub fn from_code(matrix: Option<u16>, full_range: bool, height: u32) -> Colour {
        let guess = if height >= 720 {
            Matrix::Bt709
        } else {
            Matrix::Bt601
        };
        let matrix = match matrix {
            Some(1) => Matrix::Bt709,
            Some(5) | Some(6) => Matrix::Bt601,
            Some(9) | Some(10) => Matrix::Bt2020,
            _ => guess,
        };
        Colour { matrix, full_range }
    }

    /// The conversion as fixed coefficients.
    pub fn converter(&self) -> YuvToRgb {
        let (kr, kb) = match self.matrix {
            Matrix::Bt601 => (0.299, 0.114),
            Matrix::Bt709 => (0.2126, 0.0722),
            Matrix::Bt2020 => (0.2627, 0.0593),
        };
        let kg = 1.0 - kr - kb;
        let (ys, yo, cs) = if self.full_range {
            (1.0, 0.0, 1.0)
        } else {
            (255.0 / 219.0, 16.0, 255.0 / 224.0)
        };
        YuvToRgb {
            ys,
            yo,
            rv: 2.0 * (1.0 - kr) * cs,
            gu: -2.0 * (1.0 - kb) * kb / kg * cs,
            gv: -2.0 * (1.0 - kr) * kr / kg * cs,
            bu: 2.0 * (1.0 - kb) * cs,
        }
    }
}

/// Y′CbCr → R′G′B′ (0–255) with precomputed coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YuvToRgb {
    ys: f32,
    yo: f32,
    rv: f32,
    gu: f32,
    gv: f32,
    bu: f32,
}

impl YuvToRgb {
    /// One pixel, as floats in 0–255 (not clamped: callers clamp when they store).
    #[inline]
    pub fn rgb(&self, y: u8, u: u8, v: u8) -> [f32; 3] {
        let y = (y as f32 - self.yo) * self.ys;
        let u = u as f32 - 128.0;
        let v = v as f32 - 128.0;
        [
            y + self.rv * v,
            y + self.gu * u + self.gv * v,
            y + self.bu * u,
        ]
    }

    /// One pixel as 8-bit RGB.
    #[inline]
    pub fn rgb8(&self, y: u8, u: u8, v: u8) -> [u8; 3] {
        let c = self.rgb(y, u, v);
        [q(c[0]), q(c[1]), q(c[2])]
    }
}

#[inline]
fn q(v: f32) -> u8 {
    (v + 0.5).clamp(0.0, 255.0) as u8
}

/// sRGB (0–255) → CIELAB (a*, b*) and L*, D65 (spec §8.4: sRGB → linear → XYZ → Lab).
pub struct Lab {
    lin: [f32; 256],
}

impl Default for Lab {
    fn default() -> Self {
        Self::new()
    }
}

impl Lab {
    /// The table of sRGB decoding.
    pub fn new() -> Self {
        let mut lin = [0f32; 256];
        for (i, l) in lin.iter_mut().enumerate() {
            let c = i as f32 / 255.0;
            *l = if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            };
        }
        Lab { lin }
    }

    /// (L*, a*, b*) of an 8-bit sRGB colour.
    pub fn lab(&self, rgb: [u8; 3]) -> [f32; 3] {
        let [x, y, z] = self.xyz(rgb);
        let f = |t: f32| {
            if t > 0.008_856 {
                cbrt(t)
            } else {
                7.787 * t + 16.0 / 116.0
            }
        };
        let (fx, fy, fz) = (f(x), f(y), f(z));
        [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
    }

    /// CIE XYZ over the D65 white of an 8-bit sRGB colour.
    #[inline]
    fn xyz(&self, rgb: [u8; 3]) -> [f32; 3] {
        let [r, g, b] = rgb.map(|c| self.lin[c as usize]);
        [
            (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47,
            0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b,
            (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83,
        ]
    }
}

/// The cube root of t ∈ (0.008856, 1.1] by two Halley steps in f64 from a bit-level guess:
/// bit for bit `f32::cbrt` on every input an 8-bit colour gives (the test below tries them all),
/// at half the cost (the cube roots were 4 % of the analysis).
#[inline]
fn cbrt(t: f32) -> f32 {
    let x = t as f64;
    let mut y = f64::from_bits(0x2A9F_7893_782D_A1CE + x.to_bits() / 3);
    for _ in 0..2 {
        let y3 = y * y * y;
        y = y * (y3 + 2.0 * x) / (2.0 * y3 + x);
    }
    y as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_takes_the_cube_root_of_every_8_bit_colour_exactly() {
        let lab = Lab::new();
        // All 2^24 colours in an optimised build, every third level of each channel in a
        // debug one (where all of them take half a minute).
        let step = if cfg!(debug_assertions) { 3 } else { 1 };
        let mut tried = 0usize;
        for r in (0..=255u8).step_by(step) {
            for g in (0..=255u8).step_by(step) {
                for b in (0..=255u8).step_by(step) {
                    for t in lab.xyz([r, g, b]) {
                        if t > 0.008_856 {
                            assert_eq!(cbrt(t).to_bits(), t.cbrt().to_bits(), "∛{t}");
                            tried += 1;
                        }
                    }
                }
            }
        }
        assert!(tried > 1000);
    }

    #[test]
    fn limited_range_bt709_white_black_and_red() {
        let c = Colour {
            matrix: Matrix::Bt709,
            full_range: false,
        }
        .converter();
        assert_eq!(c.rgb8(235, 128, 128), [255, 255, 255]);
        assert_eq!(c.rgb8(16, 128, 128), [0, 0, 0]);
        // BT.709 limited-range red: Y′ 63, Cb 102, Cr 240.
        let r = c.rgb8(63, 102, 240);
        assert!(r[0] >= 253 && r[1] <= 2 && r[2] <= 2, "{r:?}");
    }

    #[test]
    fn the_matrix_matters_for_saturated_colours() {
        let a = Colour {
            matrix: Matrix::Bt601,
            full_range: false,
        }
        .converter()
        .rgb8(63, 102, 240);
        let b = Colour {
            matrix: Matrix::Bt709,
            full_range: false,
        }
        .converter()
        .rgb8(63, 102, 240);
        assert!((a[0] as i32 - b[0] as i32).abs() > 15, "{a:?} {b:?}");
    }

    #[test]
    fn lab_of_white_and_red() {
        let lab = Lab::new();
        let w = lab.lab([255, 255, 255]);
        assert!(
            (w[0] - 100.0).abs() < 0.1 && w[1].abs() < 0.1 && w[2].abs() < 0.1,
            "{w:?}"
        );
        let r = lab.lab([255, 0, 0]);
        assert!(
            (r[0] - 53.24).abs() < 0.1 && (r[1] - 80.09).abs() < 0.2,
            "{r:?}"
        );
    }
}
