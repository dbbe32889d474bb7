//! Fixed-step classical Runge–Kutta (RK4) over the flat plant state, allocation-free.

/// Length of the flat plant state `(x, θ, h, ẋ, θ̇, ḣ)`.
pub const N_STATE: usize = 6;

#[inline(always)]
fn axpy(y: &[f64; N_STATE], a: f64, k: &[f64; N_STATE]) -> [f64; N_STATE] {
    let mut out = [0.0; N_STATE];
    for i in 0..N_STATE {
        out[i] = y[i] + a * k[i];
    }
    out
}

/// One RK4 step of size `h_s` (s) from `(t_s, y)` for `ẏ = f(t, y)`.
///
/// `k1` is `f(t_s, y)`, passed in so a caller that already evaluated it (the simulator does, to
/// log the accelerations at the sample) does not pay for it twice.
#[inline]
pub fn rk4_step_with_k1<F>(
    f: &mut F,
    t_s: f64,
    h_s: f64,
    y: &[f64; N_STATE],
    k1: &[f64; N_STATE],
) -> [f64; N_STATE]
where
    F: FnMut(f64, &[f64; N_STATE]) -> [f64; N_STATE],
{
    let half = 0.5 * h_s;
    let k2 = f(t_s + half, &axpy(y, half, k1));
    let k3 = f(t_s + half, &axpy(y, half, &k2));
    let k4 = f(t_s + h_s, &axpy(y, h_s, &k3));
    let mut out = [0.0; N_STATE];
    let w = h_s / 6.0;
    for i in 0..N_STATE {
        out[i] = y[i] + w * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    out
}

/// One RK4 step of size `h_s` (s) from `(t_s, y)` for `ẏ = f(t, y)`.
#[inline]
pub fn rk4_step<F>(f: &mut F, t_s: f64, h_s: f64, y: &[f64; N_STATE]) -> [f64; N_STATE]
where
    F: FnMut(f64, &[f64; N_STATE]) -> [f64; N_STATE],
{
    let k1 = f(t_s, y);
    rk4_step_with_k1(f, t_s, h_s, y, &k1)
}
