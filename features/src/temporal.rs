//! Temporal difference of three successive readings (seed 003, IV-B-1): for readings x_t, x_{t−1},
//! x_{t−2}, the encoding is [x_t − x_{t−1}, x_{t−1} − x_{t−2}] (twice the reading's width).

/// Online: push one reading per frame; until three readings exist the output is zeros, flagged.
pub struct TemporalDifference {
    width: usize,
    history: Vec<f32>,
    seen: usize,
}

impl TemporalDifference {
    pub fn new(width: usize) -> Self {
        Self { width, history: vec![0.0; 2 * width], seen: 0 }
    }

    pub fn reset(&mut self) {
        self.seen = 0;
    }

    /// Writes the 2·width encoding of `reading` into `out`; returns whether three readings existed.
    pub fn push(&mut self, reading: &[f32], out: &mut [f32]) -> bool {
        let w = self.width;
        let (prev, prev2) = self.history.split_at_mut(w);
        let full = self.seen >= 2;
        for i in 0..w {
            if full {
                out[i] = reading[i] - prev[i];
                out[w + i] = prev[i] - prev2[i];
            } else {
                out[i] = 0.0;
                out[w + i] = 0.0;
            }
        }
        prev2.copy_from_slice(prev);
        prev.copy_from_slice(reading);
        self.seen += 1;
        full
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_of_successive_readings() {
        let mut d = TemporalDifference::new(2);
        let mut out = [0.0; 4];
        assert!(!d.push(&[1.0, 10.0], &mut out));
        assert!(!d.push(&[3.0, 20.0], &mut out));
        assert_eq!(out, [0.0; 4]);
        assert!(d.push(&[6.0, 40.0], &mut out));
        assert_eq!(out, [3.0, 20.0, 2.0, 10.0]);
        assert!(d.push(&[6.0, 0.0], &mut out));
        assert_eq!(out, [0.0, -40.0, 3.0, 20.0]);
        d.reset();
        assert!(!d.push(&[1.0, 1.0], &mut out));
    }
}
