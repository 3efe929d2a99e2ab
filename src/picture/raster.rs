//! An RGB raster and the few drawing operations the pictures need.

/// An 8-bit RGB colour.
pub type Rgb = [u8; 3];

/// An RGB image, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width × height` pixels, row by row.
    pub pixels: Vec<Rgb>,
}

impl Image {
    /// An image of one colour.
    pub fn new(width: usize, height: usize, fill: Rgb) -> Self {
        Self {
            width,
            height,
            pixels: vec![fill; width * height],
        }
    }

    /// The pixel at `(x, y)`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn get(&self, x: usize, y: usize) -> Rgb {
        self.pixels[y * self.width + x]
    }

    /// Set a pixel; outside the image does nothing.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = c;
        }
    }

    /// Fill the rectangle `x0..x1 × y0..y1` (clipped).
    pub fn fill(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.max(0)..y1.min(self.height as i64) {
            for x in x0.max(0)..x1.min(self.width as i64) {
                self.pixels[y as usize * self.width + x as usize] = c;
            }
        }
    }

    /// A vertical line at `x` from `y0` to `y1` inclusive (either order).
    pub fn vline(&mut self, x: i64, y0: i64, y1: i64, c: Rgb) {
        self.fill(x, y0.min(y1), x + 1, y0.max(y1) + 1, c);
    }

    /// A horizontal line at `y` from `x0` to `x1` exclusive.
    pub fn hline(&mut self, y: i64, x0: i64, x1: i64, c: Rgb) {
        self.fill(x0, y, x1, y + 1, c);
    }

    /// The bytes `R G B R G B …`, row by row (what a PNG encoder takes).
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.pixels.iter().flatten().copied().collect()
    }
}

/// A perceptually ordered colour map (dark blue → purple → orange → pale yellow)
/// at `t` in `0..=1`.
pub fn heat(t: f64) -> Rgb {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [0.0, 0.0, 4.0]),
        (0.25, [60.0, 15.0, 110.0]),
        (0.5, [180.0, 50.0, 100.0]),
        (0.75, [250.0, 140.0, 30.0]),
        (1.0, [252.0, 255.0, 164.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let i = STOPS.iter().rposition(|(s, _)| *s <= t).unwrap_or(0).min(3);
    let (s0, c0) = STOPS[i];
    let (s1, c1) = STOPS[i + 1];
    let f = (t - s0) / (s1 - s0);
    let mix = |k: usize| (c0[k] + (c1[k] - c0[k]) * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}
