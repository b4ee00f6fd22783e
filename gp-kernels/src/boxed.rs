//! [`BoxedKernel`]: a kernel node of a type [`crate::AnyKernel`] has no variant for (a
//! [`crate::Custom`] kernel, a [`crate::Stationary`] kernel with a user's profile), behind a
//! box, so that it sits in a tree next to the built-in kernels.
//!
//! A boxed node has no saved form: serialising it (and so any tree or saved model that holds
//! it) is an error that names the kernel, and a saved file never contains one.

use std::any::Any;
use std::fmt;

use serde::Serializer;

use crate::eval::Eval;

/// A node behind a box: evaluation, plus the clone, comparison and downcast that
/// [`crate::AnyKernel`]'s derived traits need.
pub trait DynNode: Eval + fmt::Debug + Send + Sync {
    /// A boxed copy.
    fn clone_node(&self) -> Box<dyn DynNode>;
    /// Whether `other` is a node of the same type and equal to this one.
    fn eq_node(&self, other: &dyn DynNode) -> bool;
    /// The node as [`Any`], for downcasts.
    fn as_any(&self) -> &dyn Any;
}

impl<T: Eval + Clone + PartialEq + fmt::Debug + Send + Sync + 'static> DynNode for T {
    fn clone_node(&self) -> Box<dyn DynNode> {
        Box::new(self.clone())
    }

    fn eq_node(&self, other: &dyn DynNode) -> bool {
        other.as_any().downcast_ref::<T>() == Some(self)
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// A kernel node of a type without a variant of its own in [`crate::AnyKernel`], behind a box
/// (built by [`crate::AnyKernel::custom`] and [`crate::AnyKernel::boxed`]). It evaluates as
/// the node does; it compares equal to a box holding an equal node of the same type.
///
/// It cannot be serialised: saving a tree that holds one fails with an error naming the
/// kernel (see [`crate::AnyKernel::Boxed`]).
pub struct BoxedKernel(pub(crate) Box<dyn DynNode>);

impl BoxedKernel {
    pub(crate) fn new<T: DynNode + 'static>(node: T) -> Self {
        Self(Box::new(node))
    }

    /// The node's name (its [`crate::Kernel::name`]).
    pub fn name(&self) -> &'static str {
        self.0.name()
    }

    /// The node, if it is of type `N`: for example a fitted model's
    /// `Custom<MyKernel>`, to read its parameters in natural units.
    pub fn downcast_ref<N: 'static>(&self) -> Option<&N> {
        self.0.as_any().downcast_ref::<N>()
    }
}

impl Clone for BoxedKernel {
    fn clone(&self) -> Self {
        Self(self.0.clone_node())
    }
}

impl PartialEq for BoxedKernel {
    fn eq(&self, other: &Self) -> bool {
        self.0.eq_node(&*other.0)
    }
}

impl fmt::Debug for BoxedKernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// The serialiser of [`crate::AnyKernel::Boxed`]: always an error, which names the kernel.
pub(crate) fn refuse_to_serialize<S: Serializer>(
    node: &BoxedKernel,
    _serializer: S,
) -> Result<S::Ok, S::Error> {
    Err(serde::ser::Error::custom(format!(
        "kernel `{}` is a boxed kernel (AnyKernel::Boxed: a user kernel or a stationary kernel \
         with a user profile), which has no saved form; a tree or model holding it cannot be \
         serialised",
        node.name()
    )))
}
