//! Link-time proof that no panic is reachable, shared by the boards.
//!
//! With the `panic-never` feature this is the panic handler: it calls a symbol that exists nowhere, so any panic
//! call site the optimiser could not remove makes the link fail, and the build names the firmware as unsafe to
//! ship. Never enabled for host tests (the host has its own handler).

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn firmware_contains_a_reachable_panic() -> !;
    }
    // SAFETY: never linked: the build fails instead.
    unsafe { firmware_contains_a_reachable_panic() }
}
