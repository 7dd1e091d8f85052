within ReachingArm.Mechanics;
model PlanarArm3Link "Three rigid links in the horizontal plane; Lagrange equations (Eq. 15) implicit in der(omega)"
  parameter Real L[3](each unit = "m", each min = 1e-9) = data.L "Link lengths (Table 1)";
  parameter Real m[3](each unit = "kg", each min = 0) = data.m "Link masses (Table 1)";
  parameter Real Ic[3](each unit = "kg.m2", each min = 0) = data.Ic "Link inertias about their mass centres (Table 1)";
  parameter Real lg[3](each unit = "m", each min = 1e-9) = data.lg "Joint to mass-centre distances (Table 1)";
  parameter Real theta0[3](each unit = "rad", each min = -3.141592653589793, each max = 3.141592653589793) = data.theta0 "Initial joint angles";
  parameter Real omega0[3](each unit = "rad/s") = {0.0, 0.0, 0.0} "Initial joint angular velocities (default: at rest)";
  parameter Real thetaMin[3](each unit = "rad", each min = -3.141592653589793, each max = 3.141592653589793) = data.thetaMin "Lower ends of the joints' range of motion";
  parameter Real thetaMax[3](each unit = "rad", each min = -3.141592653589793, each max = 3.141592653589793) = data.thetaMax "Upper ends of the joints' range of motion";
  parameter Real kLimit(unit = "N.m/rad", min = 0) = 0 "Stiffness of the joint limits outside [thetaMin, thetaMax] (0: no limits, the paper's arm)";
  parameter Real dLimit(unit = "N.m.s/rad", min = 0) = 0 "Damping of the joint limits outside [thetaMin, thetaMax]";
  ReachingArm.Interfaces.JointFlange shoulder "Shoulder joint (theta1)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {100, 60})));
  ReachingArm.Interfaces.JointFlange elbow "Elbow joint (theta2)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {100, 0})));
  ReachingArm.Interfaces.JointFlange wrist "Wrist joint (theta3)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {100, -60})));
  Real theta[3](each unit = "rad", start = theta0, each fixed = true) "Joint angles: theta1 of the upper arm from +x, theta2 and theta3 relative";
  ReachingArm.Interfaces.RealOutput omega[3](each unit = "rad/s", start = omega0, each fixed = true) "Joint angular velocities (states; signals for the muscle paths)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {110, 90})));
  ReachingArm.Interfaces.RealOutput e[4, 2](each unit = "1") "Unit vectors along the trunk (+x, towards the shoulder), upper arm, forearm and hand" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {110, 30})));
  ReachingArm.Interfaces.RealOutput joints[4, 2](each unit = "m") "Positions of shoulder (origin), elbow, wrist and end point; row = joint" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {110, -30})));
  ReachingArm.Interfaces.RealOutput x[2](each unit = "m") "End point, Eq. (5)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-80, -110}, rotation = 270)));
  ReachingArm.Interfaces.RealOutput v[2](each unit = "m/s") "End-point velocity, Eq. (6)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-55, -110}, rotation = 270)));
  ReachingArm.Interfaces.RealOutput J[2, 3](each unit = "m") "Task Jacobian, Eq. (6)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-30, -110}, rotation = 270)));
  ReachingArm.Interfaces.RealOutput H[3, 3](each unit = "kg.m2") "Inertia matrix H(theta) of Eq. (15)" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-5, -110}, rotation = 270)));
  ReachingArm.Interfaces.RealOutput momentum[3](each unit = "N.m.s") "Generalised momentum H omega" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {20, -110}, rotation = 270)));
  ReachingArm.Interfaces.RealOutput Ekin(unit = "J") "Kinetic energy 1/2 omega' H omega" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {45, -110}, rotation = 270)));
  Real tau[3](each unit = "N.m") "Joint torques applied by the muscles";
  ReachingArm.Interfaces.RealOutput tauLimit[3](each unit = "N.m") "Joint-limit torques: a one-sided spring-damper outside [thetaMin, thetaMax], 0 inside" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {70, -110}, rotation = 270)));
  Real excess[3](each unit = "rad") "How far each joint is outside its range of motion (negative below thetaMin, 0 inside)";
  Real dH2[3, 3](each unit = "kg.m2") "Partial derivative of H with respect to theta2";
  Real dH3[3, 3](each unit = "kg.m2") "Partial derivative of H with respect to theta3";
  Real dT[3](each unit = "N.m") "Partial derivative of the kinetic energy with respect to theta";
  Real linkAngle[3](each unit = "rad") "Absolute link angles from +x: upper arm, forearm, hand";
protected
  parameter ReachingArm.Data.ArmData data "Defaults of the parameters above";
  parameter Real a(unit = "kg.m2") = m[2]*L[1]*lg[2] + m[3]*L[1]*L[2] "Coupling coefficient of cos(theta2)";
  parameter Real b(unit = "kg.m2") = m[3]*L[1]*lg[3] "Coupling coefficient of cos(theta2 + theta3)";
  parameter Real d(unit = "kg.m2") = m[3]*L[2]*lg[3] "Coupling coefficient of cos(theta3)";
  parameter Real h3(unit = "kg.m2") = Ic[3] + m[3]*lg[3]^2 "Inertia of the hand about the wrist";
  parameter Real h2(unit = "kg.m2") = Ic[2] + m[2]*lg[2]^2 + m[3]*L[2]^2 + h3 "Inertia of forearm and hand about the elbow, wrist straight, without coupling";
  parameter Real h1(unit = "kg.m2") = Ic[1] + m[1]*lg[1]^2 + m[2]*L[1]^2 + m[3]*L[1]^2 + h2 "Inertia of the arm about the shoulder, without coupling";
equation
  shoulder.phi = theta[1];
  elbow.phi = theta[2];
  wrist.phi = theta[3];
  tau[1] = shoulder.tau;
  tau[2] = elbow.tau;
  tau[3] = wrist.tau;

  der(theta) = omega;
  // d/dt(H omega) - dT/dtheta = tau, with T = 1/2 omega' H omega; this is Eq. (15):
  // Hdot omega - 1/2 d(omega' H omega)/dtheta = (Hdot/2 + S) omega.
  H*der(omega) + (dH2*omega[2] + dH3*omega[3])*omega - dT = tau + tauLimit;
  for i in 1:3 loop
    excess[i] = max(theta[i] - thetaMax[i], 0.0) + min(theta[i] - thetaMin[i], 0.0);
    // the damper acts only outside the range, like the spring
    tauLimit[i] = if theta[i] > thetaMax[i] or theta[i] < thetaMin[i] then -kLimit*excess[i] - dLimit*omega[i] else 0.0;
  end for;
  dT[1] = 0;
  dT[2] = 0.5*(dH2[1, 1]*omega[1]^2 + dH2[2, 2]*omega[2]^2 + dH2[3, 3]*omega[3]^2 + 2*(dH2[1, 2]*omega[1]*omega[2] + dH2[1, 3]*omega[1]*omega[3] + dH2[2, 3]*omega[2]*omega[3]));
  dT[3] = 0.5*(dH3[1, 1]*omega[1]^2 + dH3[2, 2]*omega[2]^2 + dH3[3, 3]*omega[3]^2 + 2*(dH3[1, 2]*omega[1]*omega[2] + dH3[1, 3]*omega[1]*omega[3] + dH3[2, 3]*omega[2]*omega[3]));

  H[1, 1] = h1 + 2*a*cos(theta[2]) + 2*b*cos(theta[2] + theta[3]) + 2*d*cos(theta[3]);
  H[1, 2] = h2 + a*cos(theta[2]) + b*cos(theta[2] + theta[3]) + 2*d*cos(theta[3]);
  H[1, 3] = h3 + b*cos(theta[2] + theta[3]) + d*cos(theta[3]);
  H[2, 2] = h2 + 2*d*cos(theta[3]);
  H[2, 3] = h3 + d*cos(theta[3]);
  H[3, 3] = h3;
  H[2, 1] = H[1, 2];
  H[3, 1] = H[1, 3];
  H[3, 2] = H[2, 3];

  dH2[1, 1] = -2*a*sin(theta[2]) - 2*b*sin(theta[2] + theta[3]);
  dH2[1, 2] = -a*sin(theta[2]) - b*sin(theta[2] + theta[3]);
  dH2[1, 3] = -b*sin(theta[2] + theta[3]);
  dH2[2, 2] = 0;
  dH2[2, 3] = 0;
  dH2[3, 3] = 0;
  dH2[2, 1] = dH2[1, 2];
  dH2[3, 1] = dH2[1, 3];
  dH2[3, 2] = dH2[2, 3];

  dH3[1, 1] = -2*b*sin(theta[2] + theta[3]) - 2*d*sin(theta[3]);
  dH3[1, 2] = -b*sin(theta[2] + theta[3]) - 2*d*sin(theta[3]);
  dH3[1, 3] = -b*sin(theta[2] + theta[3]) - d*sin(theta[3]);
  dH3[2, 2] = -2*d*sin(theta[3]);
  dH3[2, 3] = -d*sin(theta[3]);
  dH3[3, 3] = 0;
  dH3[2, 1] = dH3[1, 2];
  dH3[3, 1] = dH3[1, 3];
  dH3[3, 2] = dH3[2, 3];

  linkAngle[1] = theta[1];
  linkAngle[2] = linkAngle[1] + theta[2];
  linkAngle[3] = linkAngle[2] + theta[3];
  e[1, 1] = 1;
  e[1, 2] = 0;
  for i in 1:3 loop
    e[i + 1, 1] = cos(linkAngle[i]);
    e[i + 1, 2] = sin(linkAngle[i]);
  end for;
  joints[1, 1] = 0;
  joints[1, 2] = 0;
  for i in 1:3 loop
    joints[i + 1, :] = joints[i, :] + L[i]*e[i + 1, :];
  end for;
  x = joints[4, :];
  J[1, 3] = -L[3]*e[4, 2];
  J[1, 2] = J[1, 3] - L[2]*e[3, 2];
  J[1, 1] = J[1, 2] - L[1]*e[2, 2];
  J[2, 3] = L[3]*e[4, 1];
  J[2, 2] = J[2, 3] + L[2]*e[3, 1];
  J[2, 1] = J[2, 2] + L[1]*e[2, 1];
  v = J*omega;
  momentum = H*omega;
  Ekin = 0.5*(H[1, 1]*omega[1]^2 + H[2, 2]*omega[2]^2 + H[3, 3]*omega[3]^2) + H[1, 2]*omega[1]*omega[2] + H[1, 3]*omega[1]*omega[3] + H[2, 3]*omega[2]*omega[3];
  annotation(Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(extent = {{-100, 100}, {100, -100}}, lineColor = {0, 0, 0}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid), Line(points = {{-70, -60}, {-20, 10}, {30, -10}, {70, 40}}, color = {95, 95, 95}, thickness = 1), Text(extent = {{-150, 150}, {150, 110}}, textString = "%name", textColor = {0, 0, 255})}));
end PlanarArm3Link;
