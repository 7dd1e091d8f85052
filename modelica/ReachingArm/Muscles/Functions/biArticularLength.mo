within ReachingArm.Muscles.Functions;
function biArticularLength "Length of a straight muscle across two adjacent joints a and b, Eq. (1)"
  input Real w1(unit = "m") "Attachment distance from joint a on the link before it";
  input Real w2(unit = "m") "Attachment distance from joint b on the link after it";
  input Real Lb(unit = "m") "Length of the link between joints a and b";
  input Real sigma(unit = "1") "Side of the joints: +1 or -1 as in Eq. (1)";
  input Real phiA(unit = "rad") "Angle of joint a";
  input Real phiB(unit = "rad") "Angle of joint b";
  output Real l(unit = "m") "Muscle length";
algorithm
  l := sqrt(w1^2 + w2^2 + Lb^2 + 2*sigma*w1*Lb*cos(phiA) + 2*sigma*w2*Lb*cos(phiB) + 2*w1*w2*cos(phiA + phiB));
end biArticularLength;
