HoleId;PointX;PointY
H1;40.0;30.0
