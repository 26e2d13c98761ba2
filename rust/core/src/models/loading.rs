//! The applied pressure P(t) (Pa) as a piecewise-linear function. The step
//! grid puts a knot at every breakpoint, so each step sees one smooth piece and
//! a pulse or ramp corner costs no accuracy.

use super::pressure::Loading;

/// P(t) = c0 + c1 t on one piece (Pa, Pa/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear {
    pub c0: f64,
    pub c1: f64,
}

impl Linear {
    #[inline(always)]
    pub fn at(&self, t: f64) -> f64 {
        self.c0 + self.c1 * t
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct PressureHistory {
    /// Times where the slope or value changes (s), increasing.
    breakpoints: Vec<f64>,
    /// Piece k holds between breakpoints k-1 and k (piece 0 before the first).
    pieces: Vec<Linear>,
}

fn constant(p: f64) -> Linear {
    Linear { c0: p, c1: 0.0 }
}

impl PressureHistory {
    pub fn new(l: &Loading) -> Self {
        match l {
            Loading::Step { p } => Self {
                breakpoints: vec![],
                pieces: vec![constant(*p)],
            },
            Loading::Ramp { p, rise } => Self {
                breakpoints: vec![*rise],
                pieces: vec![
                    Linear {
                        c0: 0.0,
                        c1: p / rise,
                    },
                    constant(*p),
                ],
            },
            Loading::Pulse { p, duration } => Self {
                breakpoints: vec![*duration],
                pieces: vec![constant(*p), constant(0.0)],
            },
            Loading::Table { times, values } => {
                let mut pieces = vec![constant(values[0])];
                for k in 1..times.len() {
                    let c1 = (values[k] - values[k - 1]) / (times[k] - times[k - 1]);
                    pieces.push(Linear {
                        c0: values[k - 1] - c1 * times[k - 1],
                        c1,
                    });
                }
                pieces.push(constant(values[values.len() - 1]));
                Self {
                    breakpoints: times.clone(),
                    pieces,
                }
            }
        }
    }

    pub fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }

    /// The piece that holds on the open interval around `t_mid`.
    pub fn piece(&self, t_mid: f64) -> Linear {
        let k = self.breakpoints.partition_point(|&b| b <= t_mid);
        self.pieces[k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_holds() {
        let h = PressureHistory::new(&Loading::Table {
            times: vec![1.0, 2.0, 4.0],
            values: vec![10.0, 20.0, 0.0],
        });
        assert_eq!(h.piece(0.5).at(0.5), 10.0);
        assert_eq!(h.piece(1.5).at(1.5), 15.0);
        assert_eq!(h.piece(3.0).at(3.0), 10.0);
        assert_eq!(h.piece(9.0).at(9.0), 0.0);
    }

    #[test]
    fn pulse_switches_off() {
        let h = PressureHistory::new(&Loading::Pulse {
            p: 5.0,
            duration: 2.0,
        });
        assert_eq!(h.piece(1.9).at(2.0), 5.0);
        assert_eq!(h.piece(2.1).at(2.0), 0.0);
    }
}
