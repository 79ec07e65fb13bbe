"""Our lip track of a clip against MediaPipe 0.10.21 FaceMesh's on the same clip (for clips
with no reference track: our own rendered characters). Prints one line: Pearson r of the
opening and of the width, best lag within ±2 frames.

    python bench/mediapipe_compare.py CLIP.mp4 TRACKS.csv   # tracks.csv from `facegreet analyze`
"""
import sys, csv, cv2, numpy as np, mediapipe as mp
clip, tracks = sys.argv[1], sys.argv[2]
cap=cv2.VideoCapture(clip)
mesh=mp.solutions.face_mesh.FaceMesh(static_image_mode=False,max_num_faces=1,refine_landmarks=False)
gap,width=[],[]
while True:
    ok,bgr=cap.read()
    if not ok: break
    res=mesh.process(cv2.cvtColor(bgr,cv2.COLOR_BGR2RGB))
    if not res.multi_face_landmarks: gap.append(np.nan); width.append(np.nan); continue
    p=res.multi_face_landmarks[0].landmark
    d=lambda a,b: np.hypot(p[a].x-p[b].x,p[a].y-p[b].y)
    fw=d(234,454); gap.append(d(13,14)/fw); width.append(d(61,291)/fw)
rows=list(csv.DictReader(open(tracks)))
o=np.array([float(r['opening']) for r in rows]); w=np.array([float(r['width']) for r in rows])
g=np.array(gap); wd=np.array(width); n=min(len(o),len(g)); ok=~np.isnan(g[:n])
def best(a,b):
    out=[]
    for l in range(-2,3):
        x=a[max(l,0):n+min(l,0)]; y=b[max(-l,0):n-max(l,0)]; m=~np.isnan(y)&~np.isnan(x)
        out.append(np.corrcoef(x[m],y[m])[0,1])
    return max(out)
print(clip.split('/')[-1], 'frames', n, 'facemesh found', ok.sum(), 'opening r %.3f width r %.3f'%(best(o[:n],g[:n]),best(w[:n],wd[:n])), 'facemesh gap range %.3f-%.3f'%(np.nanmin(g),np.nanmax(g)))
