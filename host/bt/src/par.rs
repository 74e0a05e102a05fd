//! The crate's one fork-join: two independent pieces of work, the first on a scoped thread when
//! asked to (the machines this targets have two cores; a pool would only add a dependency).

/// Runs `a` and `b`, `a` on a second thread if `parallel`, and returns both results; a panic in
/// either is resumed here.
pub(crate) fn both<A: Send, B>(
    parallel: bool,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B,
) -> (A, B) {
    if !parallel {
        return (a(), b());
    }
    std::thread::scope(|scope| {
        let first = scope.spawn(a);
        let second = b();
        (join(first), second)
    })
}

/// The result of a scoped thread; its panic, if it panicked, resumed here.
pub(crate) fn join<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle
        .join()
        .unwrap_or_else(|e| std::panic::resume_unwind(e))
}
