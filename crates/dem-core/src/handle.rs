//! Typed handles to walls and force hooks, and guarded mutable access to them.
//!
//! A driver that changes a wall between steps (a servo target, a platen speed, removing a die)
//! keeps the [`WallId<T>`] that [`SimulationBuilder::add_wall`](crate::SimulationBuilder::add_wall)
//! returned and asks the simulation for [`wall_mut`](crate::Simulation::wall_mut). The
//! returned [`WallMut`] guard dereferences to the concrete wall type and, when dropped,
//! re-prepares the wall for the simulation's skin and time step and schedules a neighbour
//! rebuild, so a teleported or re-activated wall can never be missed by the contact search.
//! Hooks (bond models, body forces) get the same with [`HookId<T>`] and
//! [`hook_mut`](crate::Simulation::hook_mut).

use crate::hook::ForceHook;
use crate::wall::Wall;
use std::any::Any;
use std::marker::PhantomData;
use std::ops::{Deref, DerefMut};

/// A wall of concrete type `T` in a simulation, by its index in the wall list.
pub struct WallId<T> {
    index: u32,
    _type: PhantomData<fn() -> T>,
}

/// A force hook of concrete type `T` in a simulation, by its index in the hook list.
pub struct HookId<T> {
    index: u32,
    _type: PhantomData<fn() -> T>,
}

macro_rules! id_impls {
    ($id:ident) => {
        impl<T> $id<T> {
            pub(crate) fn new(index: usize) -> Self {
                Self {
                    index: index as u32,
                    _type: PhantomData,
                }
            }
            /// Position in the simulation's list (walls: also the index of its loads).
            pub fn index(&self) -> usize {
                self.index as usize
            }
        }
        impl<T> Clone for $id<T> {
            fn clone(&self) -> Self {
                *self
            }
        }
        impl<T> Copy for $id<T> {}
        impl<T> std::fmt::Debug for $id<T> {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}<{}>({})", stringify!($id), std::any::type_name::<T>(), self.index)
            }
        }
        impl<T> PartialEq for $id<T> {
            fn eq(&self, o: &Self) -> bool {
                self.index == o.index
            }
        }
        impl<T> Eq for $id<T> {}
    };
}
id_impls!(WallId);
id_impls!(HookId);

/// A wall handle for index `index`, of any type: for callers that look walls up by position
/// (its type is checked at each access, so a wrong `T` gives an error, never a wrong wall).
pub fn wall_id_at<T>(index: usize) -> WallId<T> {
    WallId::new(index)
}

/// Mutable access to a wall of type `T`. On drop the wall is re-prepared for the current skin
/// and time step and a neighbour rebuild is scheduled.
pub struct WallMut<'a, T: Wall + 'static> {
    pub(crate) wall: &'a mut dyn Wall,
    pub(crate) skin: f64,
    pub(crate) dt: f64,
    pub(crate) force_rebuild: &'a mut bool,
    pub(crate) rebuild: bool,
    pub(crate) _type: PhantomData<T>,
}

impl<T: Wall + 'static> Deref for WallMut<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        // the type was checked when the guard was made
        downcast_ref::<T>(&*self.wall).unwrap_or_else(|| unreachable!("wall type checked at WallMut creation"))
    }
}

impl<T: Wall + 'static> DerefMut for WallMut<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        downcast_mut::<T>(&mut *self.wall).unwrap_or_else(|| unreachable!("wall type checked at WallMut creation"))
    }
}

impl<T: Wall + 'static> WallMut<'_, T> {
    /// For a change that moves nothing (a new motion law, a servo target): the wall is still
    /// re-prepared on drop, but no neighbour rebuild is scheduled. The skin criterion stays
    /// valid because the wall reports its own displacement from the next step on. Do not use
    /// it for a teleport or a removal.
    pub fn keep_neighbours(mut self) -> Self {
        self.rebuild = false;
        self
    }
}

impl<T: Wall + 'static> Drop for WallMut<'_, T> {
    fn drop(&mut self) {
        self.wall.prepare(self.skin, self.dt);
        if self.rebuild {
            *self.force_rebuild = true;
        }
    }
}

/// Mutable access to a wall of any type, for code that knows it only by name or index
/// (stage actions). On drop the wall is re-prepared and a neighbour rebuild is scheduled, as
/// for [`WallMut`].
pub struct DynWallMut<'a> {
    pub(crate) wall: &'a mut (dyn Wall + 'static),
    pub(crate) skin: f64,
    pub(crate) dt: f64,
    pub(crate) force_rebuild: &'a mut bool,
    pub(crate) rebuild: bool,
}

impl Deref for DynWallMut<'_> {
    type Target = dyn Wall;
    fn deref(&self) -> &(dyn Wall + 'static) {
        &*self.wall
    }
}

impl DerefMut for DynWallMut<'_> {
    fn deref_mut(&mut self) -> &mut (dyn Wall + 'static) {
        &mut *self.wall
    }
}

impl DynWallMut<'_> {
    /// As [`WallMut::keep_neighbours`]: re-prepare on drop, no neighbour rebuild (for a new
    /// motion law; never for a teleport or a removal).
    pub fn keep_neighbours(mut self) -> Self {
        self.rebuild = false;
        self
    }
}

impl Drop for DynWallMut<'_> {
    fn drop(&mut self) {
        self.wall.prepare(self.skin, self.dt);
        if self.rebuild {
            *self.force_rebuild = true;
        }
    }
}

/// The concrete wall behind `w`, if it is a `T` (walls opt in through
/// [`Wall::as_any`]/[`Wall::as_any_mut`]).
pub(crate) fn downcast_ref<T: 'static>(w: &dyn Wall) -> Option<&T> {
    w.as_any().and_then(|a| a.downcast_ref::<T>())
}

pub(crate) fn downcast_mut<T: 'static>(w: &mut dyn Wall) -> Option<&mut T> {
    w.as_any_mut().and_then(|a| a.downcast_mut::<T>())
}

pub(crate) fn hook_ref<T: 'static>(h: &dyn ForceHook) -> Option<&T> {
    h.as_any().and_then(|a: &dyn Any| a.downcast_ref::<T>())
}

pub(crate) fn hook_mut<T: 'static>(h: &mut dyn ForceHook) -> Option<&mut T> {
    h.as_any_mut().and_then(|a: &mut dyn Any| a.downcast_mut::<T>())
}
