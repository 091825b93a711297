%YAML:1.0
---mr_at:1
-0.--mr_at: d
1.ÿÿÿ0e