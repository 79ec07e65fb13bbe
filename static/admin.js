// Dragging landmark dots on the admin views: pointer events (mouse, pen, touch), the drop is
// posted as a click on the view (the server casts it onto the mesh). Without script the views
// are image buttons: choose a landmark, click where it goes.
(function () {
  var form = document.querySelector('[data-views]');
  if (!form) return;
  var select = form.querySelector('select[name=name]');
  function post(view, name, px, py, shown) {
    var f = document.createElement('form');
    f.method = 'post';
    f.action = form.getAttribute('action');
    var fields = { csrf: form.querySelector('input[name=csrf]').value, name: name, view: view,
      px: px.toFixed(1), py: py.toFixed(1), shown: shown.toFixed(1) };
    Object.keys(fields).forEach(function (k) {
      var i = document.createElement('input');
      i.type = 'hidden'; i.name = k; i.value = fields[k];
      f.appendChild(i);
    });
    document.body.appendChild(f);
    f.submit();
  }
  form.querySelectorAll('.view').forEach(function (fig) {
    var view = fig.getAttribute('data-view');
    var img = fig.querySelector('.view-img');
    // With script the dots are elements (placed here: the page's CSP allows no inline style),
    // so the picture is fetched without its own.
    img.src = img.getAttribute('src') + '&dots=0';
    fig.classList.add('live');
    fig.querySelectorAll('.dot').forEach(function (dot) {
      dot.style.left = dot.getAttribute('data-x') + '%';
      dot.style.top = dot.getAttribute('data-y') + '%';
    });
    // The image button also needs its view: the clicked one is sent by formaction's query.
    img.addEventListener('click', function (e) {
      e.preventDefault();
      var r = img.getBoundingClientRect();
      post(view, select.value, e.clientX - r.left, e.clientY - r.top, r.width);
    });
    fig.querySelectorAll('.dot').forEach(function (dot) {
      dot.addEventListener('pointerdown', function (e) {
        e.preventDefault();
        dot.setPointerCapture(e.pointerId);
        dot.classList.add('dragging');
        select.value = dot.getAttribute('data-name');
      });
      dot.addEventListener('pointermove', function (e) {
        if (!dot.classList.contains('dragging')) return;
        var r = img.getBoundingClientRect();
        dot.style.left = (100 * (e.clientX - r.left) / r.width) + '%';
        dot.style.top = (100 * (e.clientY - r.top) / r.height) + '%';
      });
      dot.addEventListener('pointerup', function (e) {
        if (!dot.classList.contains('dragging')) return;
        dot.classList.remove('dragging');
        var r = img.getBoundingClientRect();
        post(view, dot.getAttribute('data-name'), e.clientX - r.left, e.clientY - r.top, r.width);
      });
    });
  });
})();
