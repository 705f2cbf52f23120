// The Ro/Ri = 2 annulus of restube's tests: Ri = 1 <= R <= Ro = 2 (Tube::with_ratio(2.0)).
// Element size lc (override with: gmsh -setnumber lc 0.05 ...).
DefineConstant[ lc = 0.1 ];
Ri = 1; Ro = 2;
Point(1) = {0, 0, 0, lc};
Point(2) = {Ri, 0, 0, lc}; Point(3) = {0, Ri, 0, lc}; Point(4) = {-Ri, 0, 0, lc}; Point(5) = {0, -Ri, 0, lc};
Point(6) = {Ro, 0, 0, lc}; Point(7) = {0, Ro, 0, lc}; Point(8) = {-Ro, 0, 0, lc}; Point(9) = {0, -Ro, 0, lc};
Circle(1) = {2, 1, 3}; Circle(2) = {3, 1, 4}; Circle(3) = {4, 1, 5}; Circle(4) = {5, 1, 2};
Circle(5) = {6, 1, 7}; Circle(6) = {7, 1, 8}; Circle(7) = {8, 1, 9}; Circle(8) = {9, 1, 6};
Curve Loop(1) = {5, 6, 7, 8};
Curve Loop(2) = {1, 2, 3, 4};
Plane Surface(1) = {1, 2};
Physical Curve("inner") = {1, 2, 3, 4};
Physical Curve("outer") = {5, 6, 7, 8};
Physical Surface("wall") = {1};
