within ReachingArm.Muscles;
model BiArticularPath "Straight muscle path across two adjacent joints a and b, Eq. (1)"
  extends ReachingArm.Interfaces.PartialMusclePath;
  parameter Real w1(unit = "m", min = 1e-9) = 0.04 "Distance of the origin from joint a, along the link before it";
  parameter Real w2(unit = "m", min = 1e-9) = 0.04 "Distance of the insertion from joint b, along the link after it";
  parameter Real Lb(unit = "m", min = 1e-9) = 0.3 "Length of the link between joints a and b";
  parameter Real sigma(unit = "1", min = -1, max = 1) = 1 "Side of the joints, the sign of Eq. (1): +1 both attachments on their links, -1 both across the joints";
  ReachingArm.Interfaces.JointFlange flange_a "Proximal joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-100, 90})));
  ReachingArm.Interfaces.JointFlange flange_b "Distal joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-100, 65})));
  ReachingArm.Interfaces.RealInput w_a(unit = "rad/s") "Angular velocity of joint a" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, 40})));
  ReachingArm.Interfaces.RealInput w_b(unit = "rad/s") "Angular velocity of joint b" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, 20})));
  ReachingArm.Interfaces.RealInput position_a[2](each unit = "m") "Position of joint a" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, 0})));
  ReachingArm.Interfaces.RealInput position_b[2](each unit = "m") "Position of joint b" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-110, -20})));
  Real Wa(unit = "m") "Moment arm about joint a, -dl/dphi_a";
  Real Wb(unit = "m") "Moment arm about joint b, -dl/dphi_b";
equation
  l = ReachingArm.Muscles.Functions.biArticularLength(w1, w2, Lb, sigma, flange_a.phi, flange_b.phi);
  Wa = (sigma*w1*Lb*sin(flange_a.phi) + w1*w2*sin(flange_a.phi + flange_b.phi))/l;
  Wb = (sigma*w2*Lb*sin(flange_b.phi) + w1*w2*sin(flange_a.phi + flange_b.phi))/l;
  vm = Wa*w_a + Wb*w_b;
  flange_a.tau = -Wa*port.f;
  flange_b.tau = -Wb*port.f;
  // insertion - origin = Lb*(middle link) + sigma*(w2*eDistal + w1*eProximal): its length is l
  origin = position_a - sigma*w1*eProximal;
  insertion = position_b + sigma*w2*eDistal;
end BiArticularPath;
