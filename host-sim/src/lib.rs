//! Full finite-element rotor plant.
