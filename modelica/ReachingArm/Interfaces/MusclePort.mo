within ReachingArm.Interfaces;
connector MusclePort "Muscle path: length (potential) and tension (flow)"
  Real l(unit = "m") "Muscle length between its attachment points";
  flow Real f(unit = "N") "Tension, positive into the component";
end MusclePort;
