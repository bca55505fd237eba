//! Scope guards for construction that fails part way.
//!
//! Each object made on the way to a finished resource is held in a [`Guard`] with the
//! call that destroys it. An early return (`?`) or a panic drops the guards, and so
//! destroys what was made so far, in reverse order of creation: locals drop last
//! declared first. On success [`Guard::keep`] hands each value on, destroying nothing.

use std::ops::{Deref, DerefMut};

/// A value and the call that destroys it, made when the guard drops unless
/// [`Guard::keep`] takes the value first.
#[must_use = "a guard dropped at once destroys its value at once"]
pub(crate) struct Guard<T, F: FnOnce(T)> {
    /// `None` only inside `keep` and `drop`, which consume the guard.
    armed: Option<(T, F)>,
}

impl<T, F: FnOnce(T)> Guard<T, F> {
    pub(crate) fn new(value: T, destroy: F) -> Self {
        Self {
            armed: Some((value, destroy)),
        }
    }

    /// The value, now the caller's to destroy; the guard's call is dropped unmade.
    pub(crate) fn keep(mut self) -> T {
        let (value, _destroy) = self.armed.take().expect("a guard holds its value");
        value
    }
}

impl<T, F: FnOnce(T)> Deref for Guard<T, F> {
    type Target = T;

    fn deref(&self) -> &T {
        &self.armed.as_ref().expect("a guard holds its value").0
    }
}

impl<T, F: FnOnce(T)> DerefMut for Guard<T, F> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.armed.as_mut().expect("a guard holds its value").0
    }
}

impl<T, F: FnOnce(T)> Drop for Guard<T, F> {
    fn drop(&mut self) {
        // Taken before the call: a destroy that panics is not made again, and the
        // guards declared before this one still drop (and destroy) while unwinding.
        if let Some((value, destroy)) = self.armed.take() {
            destroy(value);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::cell::RefCell;
    use std::panic::{AssertUnwindSafe, catch_unwind};

    use super::Guard;

    /// Makes three guarded "objects", failing after `fail_after` of them.
    fn build(log: &RefCell<Vec<String>>, fail_after: usize) -> Result<Vec<u32>, String> {
        let destroy = |v: u32| log.borrow_mut().push(format!("destroy {v}"));
        let step = |i: usize| {
            if i == fail_after {
                Err(format!("step {i} failed"))
            } else {
                Ok(())
            }
        };
        step(0)?;
        let a = Guard::new(1, destroy);
        step(1)?;
        let b = Guard::new(2, destroy);
        step(2)?;
        let c = Guard::new(3, destroy);
        step(3)?;
        Ok(vec![a.keep(), b.keep(), c.keep()])
    }

    #[test]
    fn an_error_destroys_what_was_made_in_reverse_order() {
        for (fail_after, expected) in [
            (0, vec![]),
            (1, vec!["destroy 1"]),
            (2, vec!["destroy 2", "destroy 1"]),
            (3, vec!["destroy 3", "destroy 2", "destroy 1"]),
        ] {
            let log = RefCell::new(Vec::new());
            assert!(build(&log, fail_after).is_err());
            assert_eq!(log.into_inner(), expected, "failing after {fail_after}");
        }
    }

    #[test]
    fn kept_values_are_not_destroyed() {
        let log = RefCell::new(Vec::new());
        assert_eq!(build(&log, usize::MAX), Ok(vec![1, 2, 3]));
        assert!(log.into_inner().is_empty());
    }

    #[test]
    fn guards_give_access_to_their_values() {
        let mut g = Guard::new(vec![1], |_| {});
        g.push(2);
        assert_eq!(g.len(), 2);
        assert_eq!(g.keep(), vec![1, 2]);
    }

    #[test]
    fn a_panic_destroys_each_value_once() {
        let log = RefCell::new(Vec::new());
        let result = catch_unwind(AssertUnwindSafe(|| {
            let _a = Guard::new(1, |v: u32| log.borrow_mut().push(v));
            let _b = Guard::new(2, |v: u32| log.borrow_mut().push(v));
            panic!("construction panics");
        }));
        assert!(result.is_err());
        assert_eq!(log.into_inner(), vec![2, 1]);
    }

    #[test]
    fn a_destroy_that_panics_runs_once_and_the_rest_still_run() {
        let log = RefCell::new(Vec::new());
        let result = catch_unwind(AssertUnwindSafe(|| {
            let _a = Guard::new(1, |v: u32| log.borrow_mut().push(v));
            let _b = Guard::new(2, |v: u32| {
                log.borrow_mut().push(v);
                panic!("destroy panics");
            });
        }));
        assert!(result.is_err());
        assert_eq!(log.into_inner(), vec![2, 1]);
    }
}
