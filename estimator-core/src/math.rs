//! The elementary functions generated code calls, per precision: `libm`'s, except the
//! `f32` square root, which is the FPU's `vsqrt.f32` on hard-float ARM (a Cortex-M4F runs
//! it as one instruction where libm's `sqrtf` is a ~45-instruction software routine) and
//! `libm::sqrtf` elsewhere. Both square roots round correctly, so the results are the same
//! on every target, and the IR interpreter (which calls these too) matches bit for bit.

pub use libm::{cos, cosf, exp, expf, log, logf, sin, sinf, sqrt, tan, tanf};

/// `√x`, correctly rounded: `vsqrt.f32` on hard-float ARM, `libm::sqrtf` elsewhere.
#[inline(always)]
pub fn sqrtf(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let bits: u32;
        // SAFETY: `s0` is saved and restored around its use, the value goes in and out
        // through core registers, and no memory the program sees is touched (the
        // FPU-register class needs an unstable target feature).
        unsafe {
            core::arch::asm!(
                "vpush {{s0}}",
                "vmov s0, {x}",
                "vsqrt.f32 s0, s0",
                "vmov {r}, s0",
                "vpop {{s0}}",
                x = in(reg) x.to_bits(),
                r = lateout(reg) bits,
                options(pure, nomem),
            );
        }
        f32::from_bits(bits)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}
