within ReachingArm.Muscles.Functions;
function monoArticularLength "Length of a straight muscle across one joint, Eq. (1): sqrt(r^2 + s^2 + 2 sigma r s cos(phi))"
  input Real r(unit = "m") "Attachment distance from the joint on one link";
  input Real s(unit = "m") "Attachment distance from the joint on the other link";
  input Real sigma(unit = "1") "Side of the joint: +1 or -1 as in Eq. (1)";
  input Real phi(unit = "rad") "Joint angle";
  output Real l(unit = "m") "Muscle length";
algorithm
  l := sqrt(r^2 + s^2 + 2*sigma*r*s*cos(phi));
end monoArticularLength;
