within ReachingArm.Muscles;
model MonoArticularPath "Straight muscle path across one joint, Eq. (1): l = sqrt(r^2 + s^2 + 2 sigma r s cos(phi))"
  extends ReachingArm.Interfaces.PartialMusclePath;
  parameter Real dProximal(unit = "m", min = 1e-9) = 0.05 "Distance of the origin from the joint, along the proximal link";
  parameter Real dDistal(unit = "m", min = 1e-9) = 0.05 "Distance of the insertion from the joint, along the distal link";
  parameter Real sideProximal(unit = "1", min = -1, max = 1) = 1 "+1: origin on the proximal link; -1: on its extension across the joint";
  parameter Real sideDistal(unit = "1", min = -1, max = 1) = 1 "+1: insertion on the distal link; -1: on its extension behind the joint";
  ReachingArm.Interfaces.JointFlange flange "The joint the muscle spans" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-100, 80})));
  ReachingArm.Interfaces.RealInput w(unit = "rad/s") "Angular velocity of the joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, 40})));
  ReachingArm.Interfaces.RealInput position[2](each unit = "m") "Position of the joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, 0})));
  Real W(unit = "m") "Moment arm -dl/dphi: joint torque W*F (Eq. 3)";
protected
  parameter Real sigma(unit = "1", min = -1, max = 1) = sideProximal*sideDistal "Side of the joint: the sign of Eq. (1)";
equation
  l = ReachingArm.Muscles.Functions.monoArticularLength(dProximal, dDistal, sigma, flange.phi);
  W = sigma*dProximal*dDistal*sin(flange.phi)/l;
  vm = W*w;
  flange.tau = -W*port.f;
  // |insertion - origin| = l, since the angle from eProximal to eDistal is flange.phi
  origin = position - sideProximal*dProximal*eProximal;
  insertion = position + sideDistal*dDistal*eDistal;
end MonoArticularPath;
