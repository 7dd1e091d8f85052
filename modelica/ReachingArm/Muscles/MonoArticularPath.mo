within ReachingArm.Muscles;
model MonoArticularPath "Straight muscle path across one joint, Eq. (1): l = sqrt(r^2 + s^2 + 2 sigma r s cos(phi))"
  parameter Real dProximal(unit = "m", min = 1e-9) = 0.05 "Distance of the origin from the joint, along the proximal link";
  parameter Real dDistal(unit = "m", min = 1e-9) = 0.05 "Distance of the insertion from the joint, along the distal link";
  parameter Real sideProximal(unit = "1", min = -1, max = 1) = 1 "+1: origin on the proximal link; -1: on its extension across the joint";
  parameter Real sideDistal(unit = "1", min = -1, max = 1) = 1 "+1: insertion on the distal link; -1: on its extension behind the joint";
  ReachingArm.Interfaces.JointFlange flange "The joint the muscle spans";
  ReachingArm.Interfaces.MusclePort port "Connection to the contractile element";
  ReachingArm.Interfaces.RealInput w(unit = "rad/s") "Angular velocity of the joint";
  ReachingArm.Interfaces.RealInput position[2](each unit = "m") "Position of the joint";
  ReachingArm.Interfaces.RealInput eProximal[2](each unit = "1") "Unit vector along the proximal link, towards the joint";
  ReachingArm.Interfaces.RealInput eDistal[2](each unit = "1") "Unit vector along the distal link, away from the joint";
  ReachingArm.Interfaces.RealOutput vm(unit = "m/s") "Shortening velocity vm = W w (Eq. 2)";
  Real l(unit = "m") "Path length, Eq. (1)";
  Real W(unit = "m") "Moment arm -dl/dphi: joint torque W*F (Eq. 3)";
  Real origin[2](each unit = "m") "Attachment point on the proximal side";
  Real insertion[2](each unit = "m") "Attachment point on the distal side";
protected
  parameter Real sigma(unit = "1", min = -1, max = 1) = sideProximal*sideDistal "Side of the joint: the sign of Eq. (1)";
equation
  l = ReachingArm.Muscles.Functions.monoArticularLength(dProximal, dDistal, sigma, flange.phi);
  W = sigma*dProximal*dDistal*sin(flange.phi)/l;
  port.l = l;
  vm = W*w;
  flange.tau = -W*port.f;
  // |insertion - origin| = l, since the angle from eProximal to eDistal is flange.phi
  origin = position - sideProximal*dProximal*eProximal;
  insertion = position + sideDistal*dDistal*eDistal;
end MonoArticularPath;
